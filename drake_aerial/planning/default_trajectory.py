"""A robot's own default trajectory: a screw like the paper's, sized to the arm and
started at the end effector's pose at the start, with joint references in the limits.

The paper's screw (ScrewTrajectory's defaults) flies a circle of 2 m at sqrt(2) rad/s
while climbing at 1 m/s (downward in Drake's z-up world) and turns the end effector at
the same rate about an axis 26.6 deg from the vertical. Here:

- radius and climb are the paper's times s = min(1, L / R_paper), L the distance from
  joint 1 to the end effector at the start configuration (the arm's reach) and R_paper
  the paper's 2 m radius: a circle of the arm's reach around the start, at the paper's
  rates, so the accelerations (the base's tilt and force per unit mass) are s times the
  paper's (0.17 of them on the paper's own arm);
- the offset puts the screw's start at the end effector's start position, and the
  attitude phase makes exp(phase hat(a)) the rotation about a nearest the end effector's
  start attitude (exact when that is a rotation about a, e.g. the identity);
- joints 2..n hold their start angles, or, when a start is outside its limits (with a
  margin), the middle of them;
- the reference must keep PlanLimits' default margins from Lemma 1's and Theorem 1's
  singularities. Lemma 1's (link 1's axis R1 z1 = -z1 in the world) matters most: the
  end effector turns about the world-fixed axis a, so R1 z1 = R_t (Q_n R_LE)^T z1 sweeps
  the cone about a through b = (Q_n R_LE)^T z1, and its least tilt margin over a turn is
  1 - cos|angle(a, -z1) - angle(a, b)| whatever the phase. The paper's axis keeps 0.4 on
  the paper's arm; on another arm the axis is turned about the vertical (its azimuth),
  among those whose cone keeps the margin the one whose nearest rotation is nearest the
  start attitude (the paper's azimuth on a tie). A vertical axis would pass a horizontal
  z1 through -z1 after half a turn: the tilt is only halved, never removed;
- joint 1 is not a flat output (r1 = r1a - phi): with the attitude turning with the
  circle (the axis's vertical part co-rotates with it), r1 swings about a constant as the
  tilted part nods the end effector (about 1 rad peak to peak on the paper's model).
  When the swing leaves joint 1's limits, or a margin is not kept, the next axis is
  tried, then the halved tilt, then smaller radii.

The screw's relative motion has the circle's period (the attitude turns at the same
rate and the climb is steady), so one period of samples checks the whole run.
"""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.math.jet import hat, rotation_about_axis
from drake_aerial.math.so3 import SingularConfigurationError
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.planning.branches import limit_bounds, limit_margin, reference_branches
from drake_aerial.planning.flatness import arm_geometry, flatness_inverse
from drake_aerial.planning.limits import PlanLimits
from drake_aerial.planning.trajectories import (
    JointReference, ScrewTrajectory, evaluate_flat_output)
from drake_aerial.validation import BadInputError

#: The paper's start joints (its section IV; the Scenario's initial_joints).
PAPER_START_JOINTS = (-0.5, 0.5)
#: How far inside its limits a joint reference is put (rad; a quarter of a narrower range).
JOINT_MARGIN = 0.1
#: Samples over one period for the limit and singularity checks; the least joint margin
#: kept at them (rad) covers r1 between samples (its swing's curvature over a step).
PERIOD_SAMPLES = 64
SAMPLED_MARGIN = 0.02
#: The axis tilts (fractions of the paper's), its azimuths (a full turn in this many
#: steps) and the radii (fractions of the sized one) tried; at most MAX_CHECKS screws
#: are checked over a period.
TILTS = (1.0, 0.5)
AZIMUTHS = 12
RADII = (1.0, 0.5, 0.25)
MAX_CHECKS = 12
#: The margins kept: PlanLimits' defaults.
MARGINS = PlanLimits()


def end_effector_pose(parameters: AerialManipulatorParameters, R_WB, p_WB, r):
    """(R_WE, p_WE) of the configuration (R_WB, p_WB, r): eqs. (12)-(13) forward."""
    r = np.asarray(r, dtype=float)
    R1 = np.asarray(R_WB, dtype=float) @ rotation_about_axis(parameters.z1, float(r[0]))
    geometry = arm_geometry(parameters, r[1:])
    return R1 @ geometry.Q[-1] @ geometry.R_LE, np.asarray(p_WB, float) + R1 @ geometry.p_ee


def arm_length(parameters: AerialManipulatorParameters, r) -> float:
    """The distance from joint 1 to the end effector at joints r (m)."""
    return float(np.linalg.norm(arm_geometry(parameters, np.asarray(r, float)[1:]).p_ee))


def nearest_phase(R, axis) -> float:
    """The angle t maximising tr(exp(t hat(a))^T R), a = axis / |axis|: the rotation
    about a nearest R. By Rodrigues, tr = tr R + sin t tr(hat(a)^T R)
    + (1 - cos t) tr(hat(a)^2 R)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = hat(a)
    R = np.asarray(R, float)
    return math.atan2(float(np.trace(K.T @ R)), -float(np.trace(K @ K @ R)))


def joint_reference_values(initial_joints, joint_limits=()) -> list[float]:
    """The references of joints 2..n: their start angles, or the middle of their limits
    when a start is not inside them by the margin (a one-sided limit: the margin inside
    it)."""
    values = []
    for j, value in enumerate(np.asarray(initial_joints, float)[1:], start=1):
        lower, upper = (limit_bounds(joint_limits[j]) if len(joint_limits) else
                        (-math.inf, math.inf))
        margin = min(JOINT_MARGIN, 0.25 * (upper - lower))
        if lower + margin <= value <= upper - margin:
            values.append(float(value))
        elif math.isfinite(lower) and math.isfinite(upper):
            values.append(0.5 * (lower + upper))
        else:
            values.append(lower + margin if math.isfinite(lower) else upper - margin)
    return values


def tilted_axis(tilt: float, azimuth: float = 0.0) -> np.ndarray:
    """The paper's attitude axis with its angle from the vertical scaled by ``tilt`` (1:
    the paper's), then turned about the vertical by ``azimuth`` (rad)."""
    a = np.asarray(ScrewTrajectory().attitude_axis, float)
    a = a / np.linalg.norm(a)
    vertical = np.array([0.0, 0.0, math.copysign(1.0, a[2])])
    angle = math.acos(float(np.clip(a @ vertical, -1.0, 1.0)))
    tilted = (math.sin((1.0 - tilt) * angle) * vertical
              + math.sin(tilt * angle) * a) / math.sin(angle)
    return rotation_about_axis(np.array([0.0, 0.0, 1.0]), azimuth) @ tilted


def _angle(u, v) -> float:
    return math.acos(float(np.clip(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)),
                                   -1.0, 1.0)))


def least_tilt_margin(parameters: AerialManipulatorParameters, axis, rest) -> float:
    """Lemma 1's least tilt margin 1 + z1^T R1 z1 over a turn of the attitude about
    ``axis`` with joints 2..n at ``rest`` (module docstring)."""
    geometry = arm_geometry(parameters, np.asarray(rest, float))
    z1 = parameters.z1
    b = (geometry.Q[-1] @ geometry.R_LE).T @ z1
    return 1.0 - math.cos(abs(_angle(axis, -z1) - _angle(axis, b)))


def candidate_axes(parameters, R_WE, rest) -> list[tuple[np.ndarray, float]]:
    """(axis, phase) pairs in the order tried: by tilt, then by how far the phase's
    rotation is from the start attitude R_WE (the paper's azimuth first on a tie),
    those whose cone keeps the tilt margin only."""
    candidates = []
    for tilt in TILTS:
        row = []
        for k in range(AZIMUTHS):
            axis = tilted_axis(tilt, 2.0 * math.pi * k / AZIMUTHS)
            if least_tilt_margin(parameters, axis, rest) < MARGINS.min_tilt_margin:
                continue
            phase = nearest_phase(R_WE, axis)
            cosine = 0.5 * (float(np.trace(rotation_about_axis(axis, phase).T @ R_WE)) - 1.0)
            row.append((round(math.acos(min(1.0, max(-1.0, cosine))), 9), k, axis, phase))
        candidates += [(axis, phase) for _, _, axis, phase in sorted(row, key=lambda x: x[:2])]
    return candidates


def sized_screw(parameters, start_pose, initial_joints, axis, phase, *,
                radius_fraction=1.0) -> ScrewTrajectory:
    """The paper's screw sized to the arm, started at the end effector's start position,
    with the attitude axis and phase given (module docstring)."""
    paper = ScrewTrajectory()
    _, p_WE = end_effector_pose(parameters, *start_pose, initial_joints)
    scale = min(1.0, arm_length(parameters, initial_joints) / paper.radius)
    radius = paper.radius * scale * radius_fraction
    return ScrewTrajectory(
        radius=radius, angular_rate=paper.angular_rate, handedness=paper.handedness,
        climb_rate=paper.climb_rate * scale,
        offset=(p_WE - np.array([radius, 0.0, 0.0])).tolist(),
        attitude_axis=[float(x) for x in axis], attitude_rate=paper.angular_rate,
        attitude_phase=float(phase))


def period_check(parameters, screw, references, start_pose, initial_joints,
                 joint_limits) -> str | None:
    """Why the reference over one period of the screw, from the branches the plan starts
    on, comes too near a joint limit or a singularity (MARGINS), or None when it does
    not; a singular reference is such a cause too."""
    branches = reference_branches(
        parameters, np.asarray(start_pose[0], float), initial_joints, joint_limits,
        lambda: evaluate_flat_output(screw, references, 0.0))
    bounds = [limit_bounds(limit) for limit in joint_limits]
    weight = parameters.total_mass * parameters.gravity
    current = (branches.r1a, branches.phi)
    for t in np.linspace(0.0, 2.0 * math.pi / screw.angular_rate, PERIOD_SAMPLES + 1):
        try:
            reference = flatness_inverse(
                parameters, evaluate_flat_output(screw, references, float(t)),
                r1a_branch=current[0], phi_branch=current[1],
                rest_offsets=branches.rest_offsets)
        except SingularConfigurationError as error:
            return str(error)
        current = (float(reference.r1a.value), float(reference.phi.value))
        at = f" at t={t:.3g} s"
        for j, (lower, upper) in enumerate(bounds):
            if float(limit_margin(reference.r[j], lower, upper)) < SAMPLED_MARGIN:
                return (f"joint {j + 1} at {reference.r[j]:.3g} rad{at}, limits "
                        f"[{lower:g}, {upper:g}]")
        if reference.margin_tilt < MARGINS.min_tilt_margin:
            return f"tilt margin {reference.margin_tilt:.3g}{at}"
        if reference.margin_force < MARGINS.min_force_margin:
            return f"force margin {reference.margin_force:.3g}{at}"
        if np.linalg.norm(reference.F0_B) < MARGINS.min_net_force_fraction * weight:
            return f"net force {np.linalg.norm(reference.F0_B):.3g} N{at}"
    return None


def default_trajectory(parameters: AerialManipulatorParameters, start_pose, initial_joints,
                       joint_limits=()) -> tuple[ScrewTrajectory, list[JointReference]]:
    """(screw, references of joints 2..n) for a robot starting at ``start_pose`` = (R_WB,
    p_WB) with joints ``initial_joints``; ``joint_limits``: (lower, upper) per joint (rad,
    or JointLimit entries; empty: none). The first screw of the module docstring's
    sequence whose reference keeps the limits and margins over a period; a BadInputError
    naming the last cause when none of the first MAX_CHECKS does."""
    initial_joints = np.asarray(initial_joints, dtype=float)
    if initial_joints.shape != (parameters.n,) or not np.all(np.isfinite(initial_joints)):
        raise BadInputError(f"initial_joints={initial_joints.tolist()} must be "
                            f"{parameters.n} finite angles")
    if len(joint_limits) not in (0, parameters.n):
        raise BadInputError(f"joint_limits has {len(joint_limits)} entries; give one per "
                            f"joint ({parameters.n}) or none")
    rest = joint_reference_values(initial_joints, joint_limits)
    references = [JointReference(value=v) for v in rest]
    R_WE, _ = end_effector_pose(parameters, *start_pose, initial_joints)
    axes = candidate_axes(parameters, R_WE, rest)
    cause = "no attitude axis keeps Lemma 1's tilt margin"
    checks = [(axis, phase, radius) for radius in RADII for axis, phase in axes]
    for axis, phase, radius in checks[:MAX_CHECKS]:
        screw = sized_screw(parameters, start_pose, initial_joints, axis, phase,
                            radius_fraction=radius)
        cause = period_check(parameters, screw, references, start_pose, initial_joints,
                             joint_limits) or ""
        if not cause:
            return screw, references
    raise BadInputError(f"no default screw keeps the reference inside the joint limits and "
                        f"away from the singularities ({cause}); give a trajectory")


__all__ = ["default_trajectory", "end_effector_pose", "arm_length", "nearest_phase",
           "joint_reference_values", "sized_screw", "period_check", "tilted_axis",
           "candidate_axes", "least_tilt_margin"]
