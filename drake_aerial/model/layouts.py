"""The packed vectors of the model's coordinates, for an arm of n joints: the plant state
x = (q, v) in Drake's order, the command u, the disturbance d, the shape velocity mu,
the model's geometry constants (of the compiled COM maps) and the inertial factors.

Each is one `Layout`; the compiled kernels take the fixed offsets as the module constants
below (taken from the layouts) and the n-dependent ones from the compiled helpers, which
tests/test_layouts.py checks against the layouts. A changed layout drops numba's cached
kernels on the next import (drake_aerial.kernel_cache).
"""

from __future__ import annotations

from functools import lru_cache

from numba import njit

from drake_aerial.math.layout import Layout

_OPTIONS = {"cache": True, "nogil": True}


@lru_cache
def positions_layout(n: int) -> Layout:
    """q = (the base quaternion wxyz, p_WB, r): MultibodyPlant's positions."""
    return Layout.of(("quaternion_WB", 4), ("p_WB", 3), ("r", n))


@lru_cache
def velocities_layout(n: int) -> Layout:
    """v = (w_WB_W, v_WB_W, rdot): MultibodyPlant's velocities (and generalized forces)."""
    return Layout.of(("w_WB_W", 3), ("v_WB_W", 3), ("rdot", n))


@lru_cache
def paper_velocity_layout(n: int) -> Layout:
    """zeta = (v0, w0, rdot): the paper's velocities, the base's in the base frame."""
    return Layout.of(("v0", 3), ("w0", 3), ("rdot", n))


@lru_cache
def state_layout(n: int) -> Layout:
    """x = (q, v): the plant's state."""
    return Layout.of(("q", positions_layout(n).size), ("v", velocities_layout(n).size))


@lru_cache
def shape_velocity_layout(n: int) -> Layout:
    """mu = (w0, rdot) of the shape system (3), base frame; also its generalized forces
    (tau0, tau_r)."""
    return Layout.of(("w0", 3), ("rdot", n))


@lru_cache
def command_layout(n: int) -> Layout:
    """The paper's input u = (<F0, z1>, <F0, z1_perp>, tau0, tau_r), base frame."""
    return Layout.of(("F0_z1", ()), ("F0_z1perp", ()), ("tau0", 3), ("tau_r", n))


@lru_cache
def disturbance_layout(n: int) -> Layout:
    """d = (force on the base, torque on the base, joint torques), base frame."""
    return Layout.of(("force_B", 3), ("torque_B", 3), ("tau_r", n))


@lru_cache
def geometry_layout(n: int) -> Layout:
    """The model's constants of the compiled arm geometry (`geometry_kernels`): the total
    mass, z1 and a fixed orthonormal pair x, y perpendicular to it, Lemma 1's singularity
    margin, the end-effector frame's attitude R_LE in the last link's frame (row-major),
    then the joint axes, each link's offset to the next joint (or the end effector) and
    its COM (both from its joint, in its frame), and the link masses."""
    return Layout.of(("total_mass", ()), ("z1", 3), ("x", 3), ("y", 3), ("margin_min", ()),
                     ("R_LE", (3, 3)), ("axes", (n, 3)), ("offsets", (n, 3)),
                     ("coms", (n, 3)), ("masses", n))


#: The inertial factors of one body: (mass, Ixx, Iyy, Izz).
BODY_FACTORS = Layout.of(("mass", ()), ("inertia", 3))


@lru_cache
def inertial_factors_layout(n: int) -> Layout:
    """The inertial factors body by body: the base, then links 1..n."""
    return Layout.of(("base", BODY_FACTORS.size),
                     *[(f"link{i}", BODY_FACTORS.size) for i in range(1, n + 1)])


# ----- the offsets the compiled kernels read (fixed blocks first in every layout) -----
_Q, _V, _G = positions_layout(0), velocities_layout(0), geometry_layout(0)
QUATERNION = _Q.offset("quaternion_WB")
BASE_POSITION = _Q.offset("p_WB")
JOINT_POSITIONS = _Q.offset("r")
ANGULAR_VELOCITY = _V.offset("w_WB_W")
LINEAR_VELOCITY = _V.offset("v_WB_W")
JOINT_RATES = _V.offset("rdot")
#: The sizes of the base's blocks of q and of v (each followed by the n joints).
BASE_POSITIONS, BASE_VELOCITIES = _Q.size, _V.size
#: The shape velocity mu = (w0, rdot): where rdot starts.
SHAPE_JOINTS = shape_velocity_layout(0).offset("rdot")
#: The command u: where <F0, z1>, <F0, z1_perp>, tau0 and tau_r start.
COMMAND_F0_Z1 = command_layout(0).offset("F0_z1")
COMMAND_F0_Z1PERP = command_layout(0).offset("F0_z1perp")
COMMAND_TAU0 = command_layout(0).offset("tau0")
COMMAND_TAU_R = command_layout(0).offset("tau_r")
GEOMETRY_TOTAL_MASS = _G.offset("total_mass")
GEOMETRY_Z1 = _G.offset("z1")
GEOMETRY_X = _G.offset("x")
GEOMETRY_Y = _G.offset("y")
GEOMETRY_MARGIN = _G.offset("margin_min")
GEOMETRY_R_LE = _G.offset("R_LE")
GEOMETRY_LINKS = _G.offset("axes")


@njit(**_OPTIONS)
def joint_count(state_size):
    """n of a plant state x of ``state_size`` entries."""
    return (state_size - BASE_POSITIONS - BASE_VELOCITIES) // 2


@njit(**_OPTIONS)
def velocities_size(n):
    """The length of v (and of Drake's generalized forces)."""
    return BASE_VELOCITIES + n


@njit(**_OPTIONS)
def shape_size(n):
    """The length of mu = (w0, rdot)."""
    return SHAPE_JOINTS + n


@njit(**_OPTIONS)
def command_size(n):
    """The length of the command u."""
    return COMMAND_TAU_R + n


@njit(**_OPTIONS)
def split_state(x):
    """(q, v, n) of a plant state x = (q, v)."""
    n = joint_count(x.shape[0])
    return x[: BASE_POSITIONS + n], x[BASE_POSITIONS + n:], n


@njit(**_OPTIONS)
def geometry_links(n):
    """Where the links' blocks of `geometry_layout` start (axes, offsets, coms, masses;
    a link's 3-vectors one after the other) and the layout's size."""
    links = GEOMETRY_LINKS
    return links, links + 3 * n, links + 6 * n, links + 9 * n, links + 10 * n


@njit(**_OPTIONS)
def unpack_geometry(constants, n):
    """(axes (n, 3), offsets (n, 3), coms (n, 3), masses, R_LE (3, 3), total mass, z1, x,
    y, margin) of `geometry_layout`."""
    links = GEOMETRY_LINKS
    return (constants[links: links + 3 * n].reshape(n, 3),
            constants[links + 3 * n: links + 6 * n].reshape(n, 3),
            constants[links + 6 * n: links + 9 * n].reshape(n, 3),
            constants[links + 9 * n: links + 10 * n],
            constants[GEOMETRY_R_LE: GEOMETRY_R_LE + 9].reshape(3, 3),
            constants[GEOMETRY_TOTAL_MASS], constants[GEOMETRY_Z1: GEOMETRY_Z1 + 3],
            constants[GEOMETRY_X: GEOMETRY_X + 3], constants[GEOMETRY_Y: GEOMETRY_Y + 3],
            constants[GEOMETRY_MARGIN])


__all__ = [
    "positions_layout", "velocities_layout", "paper_velocity_layout", "state_layout",
    "shape_velocity_layout", "command_layout", "disturbance_layout", "geometry_layout",
    "inertial_factors_layout", "BODY_FACTORS", "joint_count", "velocities_size",
    "shape_size", "command_size", "split_state", "geometry_links", "unpack_geometry"]
