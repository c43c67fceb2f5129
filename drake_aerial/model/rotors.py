"""A rotor-level platform: N >= 5 rotors on the base, each with its position, unit thrust
direction, spin, thrust and drag coefficients, thrust bounds and motor time constant,
and the allocation map from the rotor thrusts to the paper's base input (pure math).

The allocation map B (5 x N) takes the thrusts f (N) to (<F0, z1>, <F0, z1_perp>, tau0)
in the base frame: rotor i pushes f_i d_i at p_i, and its drag moment on the base is
-s_i (k_m / k_f) f_i d_i (a rotor of spin s_i = +1 turns counter-clockwise about d_i, its
angular velocity along +d_i, and the air's drag on it reacts on the base about -d_i).
Every d_i must lie in span(z1, z1_perp), the paper's class: the base makes no force
along z1 x z1_perp. A platform whose thrust directions are all parallel (a flat one) has
no force sideways in that plane: ``flat_platform_report`` says so and how to tilt it.

The rotors are given one by one (``rotors``) or as a model file's rotor links
(``rotor_links``, read by model.rotor_links into ``rotors`` with ``with_rotors``).

(No `from __future__ import annotations`: Drake's yaml_load_typed reads field types at
run time.)
"""


import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from drake_aerial import bounds
from drake_aerial.model.layouts import command_layout
from drake_aerial.validation import BadInputError

#: How far from 1 a thrust direction's norm, and how far from 0 its component out of
#: span(z1, z1_perp), may be.
DIRECTION_TOLERANCE = 1e-9
#: The smallest singular value of the allocation map, relative to its largest, below
#: which the map counts as rank deficient.
RANK_TOLERANCE = 1e-9
#: The paper's actuated directions of the base: (<F0, z1>, <F0, z1_perp>, tau0), the
#: command u up to tau_r.
WRENCH_SIZE = command_layout(0).offset("tau_r")
#: At most this many rotors (drake_aerial.bounds).
MAX_ROTORS = bounds.MAX_ROTORS


@dataclass
class RotorConfig:
    # Position of the rotor's centre in the base frame (m).
    position: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Unit thrust direction in the base frame; it must lie in span(z1, z1_perp).
    direction: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # +1: the rotor turns counter-clockwise about `direction` (its drag moment on the
    # base is along -direction); -1: clockwise.
    spin: int = 1
    # Thrust coefficient k_f: thrust = k_f w^2 (N s^2 / rad^2).
    thrust_coefficient: float = 8.5e-6
    # Drag (moment) coefficient k_m: drag moment = k_m w^2 (N m s^2 / rad^2).
    drag_coefficient: float = 1.36e-7
    # Thrust bounds f_min < f_max (N).
    thrust_min: float = 0.0
    thrust_max: float = 10.0
    # Motor time constant (s) of the first-order lag from the allocated thrust to the
    # thrust; 0: instantaneous (then 0 for every rotor).
    time_constant: float = 0.041

    @property
    def moment_ratio(self) -> float:
        """The drag moment on the base about ``direction`` per newton of thrust."""
        return -self.spin * self.drag_coefficient / self.thrust_coefficient


@dataclass
class PlatformConfig:
    # The rotors, at least 5 (the five actuated directions), at most 32
    # (bounds.MAX_ROTORS).
    rotors: list[RotorConfig] = field(default_factory=list)
    # Instead of `rotors`: the model file's rotor links, one per rotor (5 to 32). A
    # rotor's position is its link frame's origin, its thrust direction `rotor_axis`
    # (model.rotor_links.rotor_geometry; fill `rotors` with `with_rotors`).
    rotor_links: list[str] = field(default_factory=list)
    # The thrust axis in each rotor link's frame; empty: the axis of the revolute
    # (continuous) joint holding the link.
    rotor_axis: list[float] = field(default_factory=list)
    # The spin, coefficients, thrust bounds and time constant of the rotors read from
    # links (its position and direction are not used).
    rotor_defaults: RotorConfig = field(default_factory=RotorConfig)
    # Their spins, +1 or -1 each; empty: alternating, rotor_defaults.spin first.
    rotor_spins: list[int] = field(default_factory=list)

    @property
    def count(self) -> int:
        return len(self.rotors)

    def positions(self) -> np.ndarray:
        return np.array([r.position for r in self.rotors], dtype=float).reshape(-1, 3)

    def directions(self) -> np.ndarray:
        return np.array([r.direction for r in self.rotors], dtype=float).reshape(-1, 3)

    def thrust_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(f_min, f_max), one entry per rotor (N)."""
        return (np.array([r.thrust_min for r in self.rotors], dtype=float),
                np.array([r.thrust_max for r in self.rotors], dtype=float))

    def time_constants(self) -> np.ndarray:
        return np.array([r.time_constant for r in self.rotors], dtype=float)

    @property
    def instantaneous_motors(self) -> bool:
        return bool(np.all(self.time_constants() == 0.0))

    def check_links(self) -> "PlatformConfig":
        """The rotor-link fields alone (before the model is read): one-line
        BadInputErrors naming the field."""
        links = self.rotor_links
        if not WRENCH_SIZE <= len(links) <= MAX_ROTORS:
            raise BadInputError(
                f"platform.rotor_links has {len(links)} entries; the allocation needs at "
                f"least {WRENCH_SIZE} rotors, and at most {MAX_ROTORS}")
        if not all(isinstance(name, str) and name for name in links):
            raise BadInputError("platform.rotor_links: every entry must be a link's name")
        if len(set(links)) != len(links):
            repeated = sorted({name for name in links if links.count(name) > 1})
            raise BadInputError(f"platform.rotor_links names {repeated[0]!r} twice")
        if self.rotor_axis:
            axis = np.asarray(self.rotor_axis, dtype=float)
            if axis.shape != (3,) or not np.all(np.isfinite(axis)) or not axis.any():
                raise BadInputError(f"platform.rotor_axis={self.rotor_axis!r} must be a "
                                    "non-zero 3-vector (or empty: the rotor joints' axes)")
        if self.rotor_spins and len(self.rotor_spins) != len(links):
            raise BadInputError(
                f"platform.rotor_spins has {len(self.rotor_spins)} entries; give one per "
                f"rotor link ({len(links)}) or none (alternating)")
        for i, spin in enumerate(self.rotor_spins):
            if spin not in (-1, 1):
                raise BadInputError(f"platform.rotor_spins[{i}]={spin!r} must be 1 "
                                    "(counter-clockwise about the thrust direction) or -1")
        _check_rotor_scalars("platform.rotor_defaults", self.rotor_defaults)
        return self

    def with_rotors(self, positions, directions) -> "PlatformConfig":
        """A copy whose ``rotors`` are the rotor links' (rows of ``positions`` and
        ``directions`` in the base frame, in the order of ``rotor_links``), with
        ``rotor_defaults``' coefficients, bounds and time constant and the spins of
        ``rotor_spins`` (or alternating): an ordinary platform, its link fields empty."""
        if self.rotors:
            raise BadInputError("platform: give either rotors or rotor_links, not both")
        self.check_links()
        count = len(self.rotor_links)
        positions = np.asarray(positions, dtype=float)
        directions = np.asarray(directions, dtype=float)
        for name, rows in (("positions", positions), ("directions", directions)):
            if rows.shape != (count, 3):
                raise BadInputError(f"platform.with_rotors: {name} has shape {rows.shape}; "
                                    f"the {count} rotor links need ({count}, 3)")
        first = self.rotor_defaults.spin
        spins = self.rotor_spins or [first * (-1) ** i for i in range(count)]
        rotors = [dataclasses.replace(self.rotor_defaults, position=p.tolist(),
                                      direction=d.tolist(), spin=int(s))
                  for p, d, s in zip(positions, directions, spins)]
        return dataclasses.replace(self, rotors=rotors, rotor_links=[], rotor_axis=[],
                                   rotor_spins=[],
                                   rotor_defaults=dataclasses.replace(self.rotor_defaults))

    def validate(self, z1, z1_perp) -> "PlatformConfig":
        """One-line BadInputErrors naming the field, for the model's z1 and z1_perp."""
        if self.rotor_links:
            if self.rotors:
                raise BadInputError("platform: give either rotors or rotor_links, not both")
            self.check_links()
            raise BadInputError(
                "platform.rotor_links: the rotors are read from the model file's links "
                "(PlatformConfig.with_rotors of model.rotor_links.rotor_geometry) before "
                "the platform is checked")
        count = len(self.rotors)
        if not WRENCH_SIZE <= count <= MAX_ROTORS:
            raise BadInputError(
                f"platform.rotors has {count} entries; the allocation needs at least "
                f"{WRENCH_SIZE} (the actuated directions of F0 and tau0), and at most "
                f"{MAX_ROTORS} (drake_aerial.bounds.MAX_ROTORS)")
        normal = np.cross(np.asarray(z1, float), np.asarray(z1_perp, float))
        for i, rotor in enumerate(self.rotors):
            _check_rotor(f"platform.rotors[{i}]", rotor, normal)
        constants = self.time_constants()
        if np.any(constants == 0.0) and not np.all(constants == 0.0):
            raise BadInputError(
                "platform.rotors[*].time_constant: give 0 (instantaneous) for every rotor "
                f"or none, got {constants.tolist()}")
        rank = allocation_rank(allocation_matrix(self, z1, z1_perp))
        if rank < WRENCH_SIZE:
            report = flat_platform_report(self, z1, z1_perp)
            if report is not None:
                raise FlatPlatformError(report, platform=self, z1=z1, z1_perp=z1_perp)
            raise BadInputError(
                f"platform.rotors: the allocation map from the {count} thrusts to (F0, "
                f"tau0) has rank {rank} < {WRENCH_SIZE}: some wrench direction cannot be "
                "made (move or tilt the rotors)")
        return self


class FlatPlatformError(BadInputError):
    """A flat platform refused (its message: flat_platform_report), with what `plan`
    needs to say what a trajectory would ask of it: the platform, the base frame's z1 and
    z1_perp, and the scenario refused (set by load_scenario; None until then)."""

    def __init__(self, message: str, *, platform, z1, z1_perp):
        super().__init__(message)
        self.platform = platform
        self.z1 = np.asarray(z1, float)
        self.z1_perp = np.asarray(z1_perp, float)
        self.scenario = None


def _check_rotor(name: str, rotor: RotorConfig, normal: np.ndarray) -> None:
    for vector in ("position", "direction"):
        if len(getattr(rotor, vector)) != 3:
            raise BadInputError(f"{name}.{vector}={getattr(rotor, vector)!r} must be a "
                                "3-vector")
    d = np.asarray(rotor.direction, dtype=float)
    if abs(np.linalg.norm(d) - 1.0) > DIRECTION_TOLERANCE:
        raise BadInputError(f"{name}.direction={rotor.direction!r} must be a unit vector "
                            f"(norm {np.linalg.norm(d):.6g})")
    if abs(d @ normal) > DIRECTION_TOLERANCE:
        raise BadInputError(
            f"{name}.direction={rotor.direction!r} must lie in span(z1, z1_perp) (the "
            f"paper's class): its component along z1 x z1_perp is {d @ normal:.3g}")
    _check_rotor_scalars(name, rotor)


def _check_rotor_scalars(name: str, rotor: RotorConfig) -> None:
    if rotor.spin not in (-1, 1):
        raise BadInputError(f"{name}.spin={rotor.spin!r} must be 1 (counter-clockwise "
                            "about direction) or -1")
    if not (rotor.thrust_coefficient > 0 and math.isfinite(rotor.thrust_coefficient)):
        raise BadInputError(f"{name}.thrust_coefficient={rotor.thrust_coefficient!r} must "
                            "be positive and finite")
    if not rotor.drag_coefficient >= 0:
        raise BadInputError(f"{name}.drag_coefficient={rotor.drag_coefficient!r} must be "
                            ">= 0")
    if not rotor.thrust_min < rotor.thrust_max:
        raise BadInputError(f"{name}.thrust_min={rotor.thrust_min!r} must be below "
                            f"thrust_max={rotor.thrust_max!r}")
    if not rotor.time_constant >= 0:
        raise BadInputError(f"{name}.time_constant={rotor.time_constant!r} must be >= 0 "
                            "(0: instantaneous)")


def allocation_rank(B: np.ndarray) -> int:
    """The rank of an allocation map: its singular values above RANK_TOLERANCE times the
    largest."""
    singular = np.linalg.svd(B, compute_uv=False)
    return int(np.sum(singular > RANK_TOLERANCE * singular[0])) if singular[0] > 0 else 0


def rotor_wrenches(platform: PlatformConfig) -> np.ndarray:
    """(N, 6): row i is (force, torque) on the base about its origin, base frame, per
    newton of rotor i's thrust: (d_i, p_i x d_i + m_i d_i), m_i the moment ratio."""
    d, p = platform.directions(), platform.positions()
    ratios = np.array([r.moment_ratio for r in platform.rotors])[:, None]
    return np.hstack([d, np.cross(p, d) + ratios * d])


def allocation_matrix(platform: PlatformConfig, z1, z1_perp) -> np.ndarray:
    """B (5 x N): the thrusts (N) to (<F0, z1>, <F0, z1_perp>, tau0), base frame."""
    W = rotor_wrenches(platform)
    return np.vstack([np.asarray(z1, float) @ W[:, :3].T,
                      np.asarray(z1_perp, float) @ W[:, :3].T, W[:, 3:].T])


#: The lateral-to-normal force ratio the tilt suggested for a flat platform gives
#: (flat_platform_report).
FLAT_LATERAL_RATIO = 0.1


def _vector(v) -> str:
    return "[" + ", ".join(f"{x:.3g}" for x in np.where(np.abs(v) < 5e-4, 0.0, v)) + "]"


def tilted_alternately(platform: PlatformConfig, z1, z1_perp,
                       tilt: float) -> PlatformConfig:
    """A copy whose thrust directions are turned by +tilt, -tilt, +tilt, ... (rad, rotor
    order) about z1 x z1_perp: directions in span(z1, z1_perp) stay in it."""
    normal = np.cross(np.asarray(z1, float), np.asarray(z1_perp, float))
    normal /= np.linalg.norm(normal)
    rotors = []
    for i, rotor in enumerate(platform.rotors):
        d, angle = np.asarray(rotor.direction, float), tilt * (-1.0) ** i
        turned = (math.cos(angle) * d + math.sin(angle) * np.cross(normal, d)
                  + (1.0 - math.cos(angle)) * (normal @ d) * normal)
        rotors.append(dataclasses.replace(rotor, direction=turned.tolist()))
    return dataclasses.replace(platform, rotors=rotors)


def flat_platform_report(platform: PlatformConfig, z1, z1_perp,
                         lateral_ratio: float = FLAT_LATERAL_RATIO) -> str | None:
    """One line for a flat platform (every thrust direction parallel: the base force has
    one direction, the allocation map rank 4 at most, no force sideways in span(z1,
    z1_perp)) and what fixes it: the rotors tilted alternately about z1 x z1_perp by
    atan(lateral_ratio), whose tangent is then the largest lateral-to-normal force ratio
    of a rotor. None when the directions are not all parallel."""
    if not (lateral_ratio > 0 and math.isfinite(lateral_ratio)):
        raise BadInputError(f"lateral_ratio={lateral_ratio!r} must be positive and finite")
    d = platform.directions()
    if len(d) == 0:
        return None
    singular = np.linalg.svd(d, compute_uv=False)
    if len(singular) > 1 and singular[1] > DIRECTION_TOLERANCE * singular[0]:
        return None
    z1, z1_perp = np.asarray(z1, float), np.asarray(z1_perp, float)
    common = d[0] / np.linalg.norm(d[0])
    normal = np.cross(z1, z1_perp)
    normal /= np.linalg.norm(normal)
    missing = np.cross(normal, common)
    if np.linalg.norm(missing) > 0.5:
        missing /= np.linalg.norm(missing)
        named = {"z1 (sideways)": z1, "z1_perp": z1_perp}
        name = next((key for key, v in named.items() if abs(abs(missing @ v) - 1) < 1e-9),
                    _vector(missing))
        lacking = f"no base force along {name}"
    else:
        lacking = "its thrust out of span(z1, z1_perp)"
    rank = allocation_rank(allocation_matrix(platform, z1, z1_perp))
    tilt = math.atan(lateral_ratio)
    fixed = allocation_rank(allocation_matrix(
        tilted_alternately(platform, z1, z1_perp, tilt), z1, z1_perp))
    if fixed >= WRENCH_SIZE:
        outcome = f"rank {fixed}"
    elif platform.count < WRENCH_SIZE:
        outcome = f"only rank {fixed}: a tilted platform needs at least {WRENCH_SIZE} rotors"
    else:
        outcome = f"only rank {fixed}: move the rotors apart as well"
    return (f"platform.rotors: all {platform.count} thrust directions are parallel (a flat "
            f"platform, thrust along {_vector(common)}): the allocation map has rank "
            f"{rank} < {WRENCH_SIZE}, {lacking}; tilting the rotors alternately by "
            f"+-{math.degrees(tilt):.2f} deg about z1 x z1_perp = {_vector(normal)} "
            f"(tan = {lateral_ratio:g}, the largest lateral-to-normal force ratio) gives "
            f"{outcome}")


def tilted_rotors(count: int, *, radius: float, tilt: float, thrust_max: float,
                  thrust_min: float = 0.0, time_constant: float = 0.041,
                  thrust_coefficient: float = 8.5e-6,
                  drag_coefficient: float = 1.36e-7) -> PlatformConfig:
    """``count`` (even) rotors at equal steps on a circle of ``radius`` in the base's x-y
    plane (rotor 0 on +x), spins alternating (+1 first), thrust directions tilted
    alternately by +tilt and -tilt (rad) about the base x axis:
    d = (0, -+sin(tilt), cos(tilt)), in span(-y, z), the paper model's
    span(z1, z1_perp)."""
    rotors = []
    for k in range(count):
        angle, sign = 2.0 * math.pi * k / count, (-1.0) ** k
        rotors.append(RotorConfig(
            position=[radius * math.cos(angle), radius * math.sin(angle), 0.0],
            direction=[0.0, -sign * math.sin(tilt), math.cos(tilt)], spin=int(sign),
            thrust_coefficient=thrust_coefficient, drag_coefficient=drag_coefficient,
            thrust_min=thrust_min, thrust_max=thrust_max, time_constant=time_constant))
    return PlatformConfig(rotors=rotors)


def tilted_hexarotor(**kwargs) -> PlatformConfig:
    """``tilted_rotors(6, ...)``: the layout of the shipped ``paper_rotors``."""
    return tilted_rotors(6, **kwargs)


__all__ = ["RotorConfig", "PlatformConfig", "FlatPlatformError", "allocation_matrix",
           "allocation_rank",
           "flat_platform_report", "rotor_wrenches", "tilted_alternately", "tilted_hexarotor",
           "tilted_rotors"]
