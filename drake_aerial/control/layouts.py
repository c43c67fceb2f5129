"""The packed vectors of the compiled control laws, for an arm of n joints: the constant
arrays of the shape law, the locked law and the momentum observers, the shape law's
memory and diagnostics, the observers' estimate and memory.

Each is one `Layout`, with the blocks whose size does not depend on n first: the kernels
read those offsets as the module constants below (taken from the layouts; the constant
arrays' as one named tuple each, ``LOCKED.kp``) and the rest through the compiled
helpers, which tests/test_layouts.py checks against the layouts. The constant arrays
are packed by block name (`Layout.pack_from`): a block named as a ControllerConfig
field is that field. A changed layout drops numba's cached kernels on the next import
(drake_aerial.kernel_cache).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

from drake_aerial.math.layout import Layout
from drake_aerial.model.layouts import shape_size, shape_velocity_layout

_OPTIONS = {"cache": True, "nogil": True}


# ----- the shape law (control.shape_kernel) ------------------------------------------
@lru_cache
def shape_constants_layout(n: int) -> Layout:
    """The shape law's constants: the control period and the joint integral's bound, z1,
    z1_perp, a fixed orthonormal pair perpendicular to z1, the model's weight m g, the
    caps of omega0,d and its rate, the singularity margins, then the gains of eq. (27).
    The blocks named as ControllerConfig fields are those fields."""
    size = shape_velocity_layout(n).size
    return Layout.of(
        ("control_period", ()), ("joint_integral_limit", ()), ("z1", 3), ("z1_perp", 3),
        ("perp_x", 3), ("perp_y", 3), ("gravity_force", 3), ("desired_rate_limit", ()),
        ("desired_acceleration_limit", ()), ("force_margin_min", ()),
        ("tilt_margin_min", ()), ("k_gamma", (size, size)), ("k_mu", (size, size)),
        ("k_i_r", n))


@lru_cache
def shape_memory_layout(n: int) -> Layout:
    """What the shape law remembers between ticks: the lifted quaternion that carries the
    branch of xi_e, the branch of phi, the joint integral."""
    return Layout.of(("q_reference", 4), ("phi_branch", ()), ("joint_integral", n))


@lru_cache
def shape_diagnostics_layout(n: int) -> Layout:
    """The shape_diagnostics port: xi_e, the branch (0 principal, 1 extended),
    margin_force, |omega_e|, r_f and r_f,d."""
    return Layout.of(("xi_e", 3), ("branch", ()), ("margin_force", ()),
                     ("omega_e_norm", ()), ("r_f", n), ("r_f_d", n))


_SM, _SD = shape_memory_layout(0), shape_diagnostics_layout(0)
#: The offsets of the shape law's constants up to its gains (``SHAPE.k_gamma``; the
#: later gains move with n: `shape_gains`).
SHAPE = shape_constants_layout(0).offsets(until="k_gamma")
MEMORY_Q_REFERENCE = _SM.offset("q_reference")
MEMORY_PHI_BRANCH = _SM.offset("phi_branch")
MEMORY_JOINT_INTEGRAL = _SM.offset("joint_integral")
DIAGNOSTICS_XI_E = _SD.offset("xi_e")
DIAGNOSTICS_BRANCH = _SD.offset("branch")
DIAGNOSTICS_MARGIN_FORCE = _SD.offset("margin_force")
DIAGNOSTICS_OMEGA_E_NORM = _SD.offset("omega_e_norm")
DIAGNOSTICS_R_F = _SD.offset("r_f")


@njit(**_OPTIONS)
def shape_gains(constants, n):
    """(k_gamma, k_mu, k_i_r) of `shape_constants_layout`."""
    size = shape_size(n)
    at = SHAPE.k_gamma
    return (constants[at: at + size * size].reshape(size, size),
            constants[at + size * size: at + 2 * size * size].reshape(size, size),
            constants[at + 2 * size * size: at + 2 * size * size + n])


@njit(**_OPTIONS)
def shape_diagnostics_size(n):
    return DIAGNOSTICS_R_F + 2 * n


@njit(**_OPTIONS)
def pack_shape_diagnostics(xi_e, branch, margin_force, omega_e_norm, r_f, r_f_d):
    """The shape_diagnostics port of its blocks (`shape_diagnostics_layout`)."""
    n = r_f.shape[0]
    diagnostics = np.zeros(shape_diagnostics_size(n))
    for e in range(3):
        diagnostics[DIAGNOSTICS_XI_E + e] = xi_e[e]
    diagnostics[DIAGNOSTICS_BRANCH] = branch
    diagnostics[DIAGNOSTICS_MARGIN_FORCE] = margin_force
    diagnostics[DIAGNOSTICS_OMEGA_E_NORM] = omega_e_norm
    diagnostics[DIAGNOSTICS_R_F: DIAGNOSTICS_R_F + n] = r_f
    diagnostics[DIAGNOSTICS_R_F + n:] = r_f_d
    return diagnostics


# ----- the locked law (control.locked_kernel) ----------------------------------------
#: The locked law's constants: gains, the integral's bound and zone, the acceleration
#: cap, the controller model's mass, z1, z1_perp, the weight m g (eq. 15) and the gravity
#: vector g just after it (as the compensation moves both), the singularity margin. The
#: blocks named as ControllerConfig fields are those fields.
LOCKED_CONSTANTS = Layout.of(
    ("kp", 3), ("kv", 3), ("ki", 3), ("integral_limit", ()), ("integral_zone", ()),
    ("acceleration_limit", ()), ("m", ()), ("z1", 3), ("z1_perp", 3),
    ("gravity_force", 3), ("g_W", 3), ("margin_min", ()))
#: Their offsets (``LOCKED.kp``).
LOCKED = LOCKED_CONSTANTS.offsets()


# ----- the momentum observers (control.compensation_kernel) --------------------------
@lru_cache
def estimate_layout(n: int) -> Layout:
    """The wrench_estimate port: f_hat (world frame) and tau_hat = (tau0_hat (base
    frame), the joints' torques), the shape system's generalized force."""
    return Layout.of(("f_hat_W", 3), ("tau_hat", shape_velocity_layout(n).size))


@lru_cache
def observer_constants_layout(n: int) -> Layout:
    """The observers' constants: the model's mass, the period, the filter gain, z1,
    z1_perp, the gravity vector, then the bounds of the estimate."""
    return Layout.of(("m", ()), ("period", ()), ("alpha", ()), ("z1", 3), ("z1_perp", 3),
                     ("g_W", 3), ("limits", estimate_layout(n).size))


@lru_cache
def observer_memory_layout(n: int) -> Layout:
    """The observers' memory, the estimate first: the COM velocity and its known force
    at the last tick, mu and the shape system's known force there, M there, and whether
    a tick has been recorded."""
    size = shape_velocity_layout(n).size
    return Layout.of(("estimate", estimate_layout(n).size), ("v_com", 3), ("known_com", 3),
                     ("mu", size), ("known_shape", size), ("M", (size, size)),
                     ("started", ()))


#: The offsets of the observers' constants (``OBSERVER.alpha``; the limits, last, are
#: the only block whose size moves with n).
OBSERVER = observer_constants_layout(0).offsets()
ESTIMATE_F_HAT = estimate_layout(0).offset("f_hat_W")
ESTIMATE_TAU_HAT = estimate_layout(0).offset("tau_hat")


@njit(**_OPTIONS)
def estimate_size(n):
    return ESTIMATE_TAU_HAT + shape_size(n)


@njit(**_OPTIONS)
def observer_memory_offsets(n):
    """Where v_com, mu and M start in `observer_memory_layout` (known_com follows v_com
    by 3, known_shape follows mu by the shape size)."""
    at_v = estimate_size(n)
    at_mu = at_v + 6
    return at_v, at_mu, at_mu + 2 * shape_size(n)


__all__ = [
    "shape_constants_layout", "shape_memory_layout", "shape_diagnostics_layout",
    "LOCKED_CONSTANTS", "LOCKED", "SHAPE", "OBSERVER", "estimate_layout", "observer_constants_layout",
    "observer_memory_layout", "shape_gains", "pack_shape_diagnostics",
    "shape_diagnostics_size", "estimate_size", "observer_memory_offsets"]
