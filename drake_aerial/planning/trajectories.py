"""Flat-output trajectories y1(t) = (h_t(t), r2..rn(t)) with exact derivatives to order 4.

Every end-effector pose kind is a `PoseTrajectory` and every joint reference kind a
`JointTrajectory` (protocols): the shipped families here are dataclasses (so a scenario
can give them in YAML) whose ``pose(t)`` / ``jet(t)`` return jets, and whose compiled
forms (`trajectory_kernels`) the flat-output source calls per tick.
"""


import math
import numbers
import typing
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RollPitchYaw

from drake_aerial.math.jet import Jet, rotation_about_axis
from drake_aerial.math.so3 import log_so3
from drake_aerial.planning import trajectory_kernels
from drake_aerial.bounds import MAX_WAYPOINTS
from drake_aerial.validation import BadInputError

#: Derivative order every flat output supplies (COM snap needs the 4th).
FLAT_ORDER = 4
#: Derivatives 0..FLAT_ORDER: the compiled kernels' ``count`` (layouts.DERIVATIVE_COUNT).
_COUNT = FLAT_ORDER + 1


@typing.runtime_checkable
class PoseTrajectory(typing.Protocol):
    """An end-effector pose h_t,d(t) as the flat-output source and the planner use it.
    The kinds: ScrewTrajectory, WaypointTrajectory, PoseKnots (YAML knots) and
    DrakePoseTrajectory (Drake trajectories, e.g. a PiecewisePose)."""

    def validate(self) -> "PoseTrajectory":
        """Raises ValueError naming what is wrong; returns self."""

    def check_run(self, duration: float) -> None:
        """Raises ValueError when a run over [0, duration] cannot use it as it is."""

    def pose(self, t: float, order: int = FLAT_ORDER) -> tuple[Jet, Jet]:
        """(R_WE, p_WE) as jets of the given order at time t."""

    def compiled_flat_output(self, joints: list):
        """t -> y1 packed (`layouts.y1_layout`: R_WE, p_WE, r2..rn, derivatives
        0..FLAT_ORDER) as compiled calls, with these joint references; None when this pose
        or a joint has no compiled form (the readable ``pose`` and ``jet`` then serve)."""


@typing.runtime_checkable
class JointTrajectory(typing.Protocol):
    """A joint reference r_j,d(t) (one of joints 2..n): JointReference (a sinusoid),
    JointKnots (YAML knots) and DrakeJointReference (a 1 x 1 Drake trajectory)."""

    def validate(self) -> "JointTrajectory":
        """Raises ValueError naming what is wrong; returns self."""

    def check_run(self, duration: float) -> None:
        """Raises ValueError when a run over [0, duration] cannot use it as it is."""

    def jet(self, t: float, order: int = FLAT_ORDER) -> Jet:
        """r_j,d as a jet of the given order at time t."""

    def compiled(self):
        """t -> derivatives 0..FLAT_ORDER as a (FLAT_ORDER + 1, 1) array in a compiled
        call, or None."""


@dataclass
class FlatOutput:
    """y1 at one time, as jets of order FLAT_ORDER."""
    t: float
    R_t: Jet      # end-effector attitude R_WE, shape (3, 3)
    p_t: Jet      # end-effector position p_WE, shape (3,)
    r_rest: Jet   # joints r2..rn, shape (n - 1,)


@dataclass
class ScrewTrajectory:
    """p_t = offset + (radius cos(w t), handedness radius sin(w t), climb_rate t),
    R_t = exp((attitude_rate t + attitude_phase) hat(a)), a = attitude_axis / |.|.

    The defaults are the paper's example in Drake's z-up world (docs/design.md §2).
    """
    # Circle radius (m) and angular rate (rad/s).
    radius: float = 2.0
    angular_rate: float = math.sqrt(2.0)
    # +1 or -1: direction of travel around the circle, seen from +z.
    handedness: float = -1.0
    # Vertical speed (m/s).
    climb_rate: float = -1.0
    # Constant added to the position (m).
    offset: list[float] = field(default_factory=lambda: [-2.0, 0.0, 0.0])
    # Attitude: rotation axis (any nonzero vector), rate (rad/s) and phase (rad).
    attitude_axis: list[float] = field(default_factory=lambda: [0.0, -0.5, -1.0])
    attitude_rate: float = math.sqrt(2.0)
    attitude_phase: float = math.pi

    def validate(self) -> "ScrewTrajectory":
        axis = np.asarray(self.attitude_axis, dtype=float)
        if axis.shape != (3,) or not np.linalg.norm(axis) > 1e-12:
            raise BadInputError(f"trajectory.attitude_axis={self.attitude_axis!r} must be a "
                                "nonzero 3-vector")
        if self.handedness not in (1.0, -1.0):
            raise BadInputError(f"trajectory.handedness={self.handedness!r} must be +1 or -1")
        return self

    def pose(self, t: float, order: int = FLAT_ORDER) -> tuple[Jet, Jet]:
        w, rho = self.angular_rate, self.radius
        p = np.zeros((order + 1, 3))
        for k in range(order + 1):
            phase = w * t + k * math.pi / 2.0
            p[k, 0] = rho * w**k * math.cos(phase)
            p[k, 1] = self.handedness * rho * w**k * math.sin(phase)
        p[0] += np.asarray(self.offset, float) + [0.0, 0.0, self.climb_rate * t]
        if order >= 1:
            p[1, 2] += self.climb_rate
        a = np.asarray(self.attitude_axis, float)
        a = a / np.linalg.norm(a)
        angle = Jet.from_derivatives(
            [self.attitude_rate * t + self.attitude_phase, self.attitude_rate]
            + [0.0] * (order - 1))
        return rotation_about_axis(a, angle), Jet.from_derivatives(p)

    def check_run(self, duration: float) -> None:
        """Defined at every time: any run can use it."""

    def compiled_flat_output(self, joints: list):
        """One compiled call per time (`trajectory_kernels.screw_flat_output_packed`) with
        sinusoid joint references; None with other joint references."""
        arguments = self.kernel_arguments(joints)
        if arguments is None:
            return None
        screw, joint_parameters = arguments
        return lambda t: trajectory_kernels.screw_flat_output_packed(
            float(t), screw, joint_parameters, _COUNT)

    def kernel_arguments(self, joints: list):
        """(the screw's numbers as `trajectory_kernels.screw_flat_output_packed` takes
        them, the sinusoid joints' parameters) with sinusoid joint references, else None."""
        joint_parameters = sinusoid_parameters(joints)
        if joint_parameters is None:
            return None
        axis = np.asarray(self.attitude_axis, float)
        axis = axis / np.linalg.norm(axis)
        screw = np.concatenate([
            [self.radius, self.angular_rate, self.handedness, self.climb_rate],
            np.asarray(self.offset, float), axis, [self.attitude_rate, self.attitude_phase]])
        return screw, joint_parameters


# The C^4 smoothstep: s(0)=0, s(1)=1 and derivatives 1..4 vanish at both ends.
_SMOOTHSTEP = np.polynomial.Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])


def _smoothstep_jet(tau: float, duration: float, order: int) -> Jet:
    """Jet in t of s((t - t0) / duration), given tau = (t - t0) / duration."""
    values, poly = [], _SMOOTHSTEP
    for k in range(order + 1):
        values.append(poly(tau) / duration**k)
        poly = poly.deriv()
    return Jet.from_derivatives(values)


def check_waypoint_count(name: str, times) -> None:
    """At most bounds.MAX_WAYPOINTS times, checked before anything is built of them."""
    if isinstance(times, (list, tuple, np.ndarray)) and len(times) > MAX_WAYPOINTS:
        raise BadInputError(f"{name} has {len(times)} entries, more than {MAX_WAYPOINTS} "
                            "(drake_aerial.bounds.MAX_WAYPOINTS)")


@dataclass
class WaypointTrajectory:
    """Timed end-effector pose waypoints, joined by a C^4 interpolation that comes to
    rest at every waypoint: position along the straight segment and attitude along the
    geodesic, both timed by the degree-9 smoothstep (derivatives 1..4 vanish at the
    waypoints). The pose is held before the first and after the last time.
    """
    # Strictly increasing waypoint times (s).
    times: list[float] = field(default_factory=lambda: [0.0, 2.0])
    # End-effector positions p_WE (m), one per time.
    positions: list[list[float]] = field(
        default_factory=lambda: [[0.0, 0.0, 0.0], [0.5, 0.0, 0.5]])
    # End-effector attitudes as roll-pitch-yaw (rad, Drake's RollPitchYaw), one per time.
    rpy: list[list[float]] = field(
        default_factory=lambda: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]])

    def validate(self) -> "WaypointTrajectory":
        check_waypoint_count("trajectory.times", self.times)
        times = np.asarray(self.times, dtype=float)
        if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
            raise BadInputError(f"trajectory.times={self.times!r} must be >= 2 strictly "
                                "increasing values")
        for name in ("positions", "rpy"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (times.size, 3) or not np.all(np.isfinite(value)):
                raise BadInputError(f"trajectory.{name} must hold one finite 3-vector per "
                                    f"time ({times.size}), got shape {value.shape}")
        return self

    def pose(self, t: float, order: int = FLAT_ORDER) -> tuple[Jet, Jet]:
        times = np.asarray(self.times, float)
        positions = np.asarray(self.positions, float)
        rotations = [RollPitchYaw(rpy).ToRotationMatrix().matrix() for rpy in self.rpy]
        i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2))
        duration = times[i + 1] - times[i]
        raw = (t - times[i]) / duration
        tau = float(np.clip(raw, 0.0, 1.0))
        s = _smoothstep_jet(tau, duration, order)
        if tau != raw:  # held before the first and after the last time: at rest to any order
            s = Jet.constant(s.value, order)
        p = Jet.constant(positions[i], order) + s * (positions[i + 1] - positions[i])
        xi = log_so3(rotations[i].T @ rotations[i + 1])
        angle = float(np.linalg.norm(xi))
        if angle < 1e-12:
            R = Jet.constant(rotations[i], order)
        else:
            R = rotations[i] @ rotation_about_axis(xi / angle, s * angle)
        return R, p

    def check_run(self, duration: float) -> None:
        """Held at rest outside its times: any run can use it."""

    def compiled_flat_output(self, joints: list):
        """One compiled call per time (`trajectory_kernels.waypoint_flat_output`) with
        sinusoid joint references; None with other joint references."""
        joint_parameters = sinusoid_parameters(joints)
        if joint_parameters is None:
            return None
        times = np.asarray(self.times, float)
        rotations = np.array([RollPitchYaw(rpy).ToRotationMatrix().matrix()
                              for rpy in self.rpy])
        axes, angles = np.zeros((times.size - 1, 3)), np.zeros(times.size - 1)
        for i in range(times.size - 1):   # the geodesic of each segment
            xi = log_so3(rotations[i].T @ rotations[i + 1])
            angles[i] = float(np.linalg.norm(xi))
            if angles[i] >= 1e-12:
                axes[i] = xi / angles[i]
        positions = np.asarray(self.positions, float)
        return lambda t: trajectory_kernels.waypoint_flat_output(
            float(t), times, positions, rotations, axes, angles, joint_parameters, _COUNT)


@dataclass
class JointReference:
    """r_j(t) = value + amplitude sin(2 pi frequency t + phase) (rad)."""
    value: float = 0.0
    amplitude: float = 0.0
    frequency: float = 0.0   # Hz
    phase: float = 0.0       # rad

    def jet(self, t: float, order: int = FLAT_ORDER) -> Jet:
        w = 2.0 * math.pi * self.frequency
        d = [self.amplitude * w**k * math.sin(w * t + self.phase + k * math.pi / 2.0)
             for k in range(order + 1)]
        d[0] += self.value
        return Jet.from_derivatives(d)

    def validate(self) -> "JointReference":
        """Every field is a finite number (Scenario.validate checks the same)."""
        for name in ("value", "amplitude", "frequency", "phase"):
            value = getattr(self, name)
            if not (isinstance(value, numbers.Real) and math.isfinite(value)):
                raise BadInputError(f"joint reference {name}={value!r} must be a finite "
                                    "number")
        return self

    def check_run(self, duration: float) -> None:
        """Defined at every time: any run can use it."""

    def compiled(self):
        parameters = sinusoid_parameters([self])
        return lambda t: trajectory_kernels.joint_references(t, parameters, _COUNT)


def sinusoid_parameters(joints: list) -> typing.Optional[np.ndarray]:
    """(n - 1, 4) = (value, amplitude, frequency, phase) per joint when every joint is a
    JointReference (the compiled kernels' form of them), else None."""
    if not all(isinstance(j, JointReference) for j in joints):
        return None
    return np.array([[j.value, j.amplitude, j.frequency, j.phase] for j in joints],
                    float).reshape(len(joints), 4)


def compiled_joints(joints: list):
    """t -> r2..rn derivatives (FLAT_ORDER + 1, n - 1) as compiled calls: one for all
    when every joint is a JointReference, else one per joint; None if some joint has no
    compiled form."""
    parameters = sinusoid_parameters(joints)
    if parameters is not None:  # one call for all
        return lambda t: trajectory_kernels.joint_references(t, parameters, _COUNT)
    blocks = [joint.compiled() for joint in joints]
    if any(block is None for block in blocks):
        return None
    return lambda t: np.concatenate([block(t) for block in blocks], axis=1)


def evaluate_flat_output(pose_trajectory, joints: list[JointReference], t: float,
                         order: int = FLAT_ORDER) -> FlatOutput:
    """y1(t) as jets: the pose family plus the references of joints 2..n."""
    R_t, p_t = pose_trajectory.pose(t, order)
    if joints:
        r_rest = Jet(np.stack([j.jet(t, order).c for j in joints], axis=-1))
    else:
        r_rest = Jet(np.zeros((order + 1, 0)))
    return FlatOutput(t=t, R_t=R_t, p_t=p_t, r_rest=r_rest)


__all__ = ["FLAT_ORDER", "FlatOutput", "PoseTrajectory", "JointTrajectory",
           "ScrewTrajectory", "WaypointTrajectory", "JointReference", "compiled_joints",
           "sinusoid_parameters", "evaluate_flat_output"]
