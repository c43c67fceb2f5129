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
- joint 1 is not a flat output (r1 = r1a - phi): with the attitude turning with the
  circle (the axis's vertical part co-rotates with it), r1 swings about a constant as the
  tilted part nods the end effector (about 1 rad peak to peak on the paper's model). When
  that swing leaves joint 1's limits, or the reference is singular, the axis is tilted
  less (halved, down to the vertical, where r1 is constant), then the radius shrinks.

The screw's relative motion has the circle's period (the attitude turns at the same
rate and the climb is steady), so one period of samples checks the whole run.
"""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.math.jet import hat, rotation_about_axis
from drake_aerial.math.so3 import SingularConfigurationError
from drake_aerial.model.parameters import AerialManipulatorParameters, paper_parameters
from drake_aerial.planning.branches import limit_bounds, limit_margin, reference_branches
from drake_aerial.planning.flatness import arm_geometry, flatness_inverse
from drake_aerial.planning.trajectories import (
    JointReference, ScrewTrajectory, evaluate_flat_output)
from drake_aerial.validation import BadInputError

#: The paper's start joints (its section IV; the Scenario's initial_joints).
PAPER_START_JOINTS = (-0.5, 0.5)
#: How far inside its limits a joint reference is put (rad; a quarter of a narrower range).
JOINT_MARGIN = 0.1
#: Samples over one period for the joint-limit and singularity check; the least margin
#: kept at them (rad) covers r1 between samples (its swing's curvature over a step).
PERIOD_SAMPLES = 64
SAMPLED_MARGIN = 0.02
#: The axis tilts (fractions of the paper's) and radii (fractions of the sized one) tried.
TILTS = (1.0, 0.5, 0.25, 0.0)
RADII = (1.0, 0.5, 0.25, 0.0)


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
    about a nearest R (Rodrigues: tr = tr R + sin t tr(hat(a)^T R) + (1 - cos t) tr(hat(a)^2 R))."""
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


def tilted_axis(tilt: float, axis=None) -> list[float]:
    """The paper's attitude axis turned toward the vertical it co-rotates about, to the
    fraction ``tilt`` of its angle from it (1: the paper's, 0: the vertical)."""
    a = np.asarray(ScrewTrajectory().attitude_axis if axis is None else axis, float)
    a = a / np.linalg.norm(a)
    vertical = np.array([0.0, 0.0, math.copysign(1.0, a[2])])
    angle = math.acos(float(np.clip(a @ vertical, -1.0, 1.0)))
    if angle == 0.0:
        return vertical.tolist()
    return ((math.sin((1.0 - tilt) * angle) * vertical + math.sin(tilt * angle) * a)
            / math.sin(angle)).tolist()


def sized_screw(parameters, start_pose, initial_joints, *, tilt=1.0,
                radius_fraction=1.0) -> ScrewTrajectory:
    """The paper's screw sized to the arm and started at the end effector's start pose
    (module docstring); ``tilt`` and ``radius_fraction`` scale the axis's tilt and the
    radius."""
    paper = ScrewTrajectory()
    R_WE, p_WE = end_effector_pose(parameters, *start_pose, initial_joints)
    scale = min(1.0, arm_length(parameters, initial_joints) / paper.radius)
    radius = paper.radius * scale * radius_fraction
    axis = tilted_axis(tilt)
    return ScrewTrajectory(
        radius=radius, angular_rate=paper.angular_rate, handedness=paper.handedness,
        climb_rate=paper.climb_rate * scale,
        offset=(p_WE - np.array([radius, 0.0, 0.0])).tolist(), attitude_axis=axis,
        attitude_rate=paper.angular_rate, attitude_phase=nearest_phase(R_WE, axis))


def period_margin(parameters, screw, references, start_pose, initial_joints,
                  joint_limits) -> float:
    """The least distance (rad) of any joint of the reference to its limits over one
    period of the screw, from the branches the plan starts on (+inf without limits);
    raises SingularConfigurationError where the reference is singular."""
    R_WB = np.asarray(start_pose[0], float)
    branches = reference_branches(
        parameters, R_WB, initial_joints, joint_limits,
        lambda: evaluate_flat_output(screw, references, 0.0))
    bounds = [limit_bounds(limit) for limit in joint_limits]
    current, least = (branches.r1a, branches.phi), math.inf
    for t in np.linspace(0.0, 2.0 * math.pi / screw.angular_rate, PERIOD_SAMPLES + 1):
        reference = flatness_inverse(
            parameters, evaluate_flat_output(screw, references, float(t)),
            r1a_branch=current[0], phi_branch=current[1],
            rest_offsets=branches.rest_offsets)
        current = (float(reference.r1a.value), float(reference.phi.value))
        for j, (lower, upper) in enumerate(bounds):
            least = min(least, float(limit_margin(reference.r[j], lower, upper)))
    return least


def default_trajectory(parameters: AerialManipulatorParameters, start_pose, initial_joints,
                       joint_limits=()) -> tuple[ScrewTrajectory, list[JointReference]]:
    """(screw, references of joints 2..n) for a robot starting at ``start_pose`` = (R_WB,
    p_WB) with joints ``initial_joints``; ``joint_limits``: (lower, upper) per joint (rad,
    or JointLimit entries; empty: none). The first screw of the module docstring's
    sequence whose reference stays regular and inside the limits over a period; a
    BadInputError when none does."""
    initial_joints = np.asarray(initial_joints, dtype=float)
    if initial_joints.shape != (parameters.n,) or not np.all(np.isfinite(initial_joints)):
        raise BadInputError(f"initial_joints={initial_joints.tolist()} must be "
                            f"{parameters.n} finite angles")
    if len(joint_limits) not in (0, parameters.n):
        raise BadInputError(f"joint_limits has {len(joint_limits)} entries; give one per "
                            f"joint ({parameters.n}) or none")
    references = [JointReference(value=v)
                  for v in joint_reference_values(initial_joints, joint_limits)]
    candidates = ([(tilt, 1.0) for tilt in TILTS]
                  + [(0.0, radius) for radius in RADII[1:]])
    cause = ""
    for tilt, radius in candidates:
        screw = sized_screw(parameters, start_pose, initial_joints, tilt=tilt,
                            radius_fraction=radius)
        try:
            margin = period_margin(parameters, screw, references, start_pose,
                                   initial_joints, joint_limits)
        except SingularConfigurationError as error:
            cause = str(error)
            continue
        if margin >= SAMPLED_MARGIN:
            return screw, references
        cause = f"a joint comes {-margin:.3g} rad beyond its limits" if margin < 0 else (
            f"a joint comes within {margin:.3g} rad of its limits")
    raise BadInputError(f"no default screw keeps the reference regular and inside the "
                        f"joint limits ({cause}, even on the vertical axis at rest); give "
                        "a trajectory")


__all__ = ["default_trajectory", "end_effector_pose", "arm_length", "nearest_phase",
           "joint_reference_values", "sized_screw", "period_margin", "tilted_axis"]
