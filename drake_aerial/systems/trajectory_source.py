"""FlatOutputTrajectorySource: the desired flat output y1,d(t) and its derivatives."""

from __future__ import annotations

import functools

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import LeafSystem

from drake_aerial.math.so3 import log_so3
from drake_aerial.planning import trajectory_kernels
from drake_aerial.planning.trajectories import (
    FLAT_ORDER, FlatOutput, JointReference, ScrewTrajectory, WaypointTrajectory,
    evaluate_flat_output)

_K = FLAT_ORDER + 1


class FlatOutputTrajectorySource(LeafSystem):
    """The end-effector pose and joints r2..rn to track, with derivatives 0..4.

    .. pydrake_system::

        name: FlatOutputTrajectorySource
        output_ports:
        - R_WE_derivatives
        - p_WE_derivatives
        - r_rest_derivatives

    Each port stacks [x, x', x'', x''', x''''] of its quantity (R_WE row-major). The
    outputs depend on time only.
    """

    def __init__(self, *, pose_trajectory, joint_references: list[JointReference]):
        super().__init__()
        pose_trajectory.validate()
        self._pose = pose_trajectory
        self._joints = list(joint_references)
        n_rest = len(self._joints)
        self._compiled = compiled_flat_output(pose_trajectory, self._joints)
        # One compiled call per time; the three ports are slices of its packed result,
        # remembered for the last time asked (the outputs depend on time only, so this is
        # a cache keyed on the time, without a cache entry's own Python call).
        self._last = (None, None)
        time_only = {self.time_ticket()}
        for name, start, stop in (("R_WE_derivatives", 0, 9 * _K),
                                  ("p_WE_derivatives", 9 * _K, 12 * _K),
                                  ("r_rest_derivatives", 12 * _K, (12 + n_rest) * _K)):
            self.DeclareVectorOutputPort(name, stop - start,
                                         functools.partial(self._calc_port, slice(start, stop)),
                                         prerequisites_of_calc=time_only)

    def _flat(self, t: float) -> np.ndarray:
        last_t, packed = self._last
        if t != last_t:
            packed = self._compiled(t)
            self._last = (t, packed)
        return packed

    def _calc_port(self, part: slice, context, output) -> None:
        output.SetFromVector(self._flat(context.get_time())[part])

    def evaluate(self, t: float) -> FlatOutput:
        """y1,d at time t, without a context (the readable definition, on jets)."""
        return evaluate_flat_output(self._pose, self._joints, t)


def compiled_flat_output(pose_trajectory, joints: list[JointReference]):
    """t -> the packed ports [R_WE, p_WE, r2..rn] (derivatives 0..FLAT_ORDER) as one
    compiled call (`trajectory_kernels`) for the given trajectory."""
    joint_parameters = np.array([[j.value, j.amplitude, j.frequency, j.phase]
                                 for j in joints], float).reshape(len(joints), 4)
    if isinstance(pose_trajectory, ScrewTrajectory):
        screw = pose_trajectory
        axis = np.asarray(screw.attitude_axis, float)
        axis = axis / np.linalg.norm(axis)
        offset = np.asarray(screw.offset, float)
        return lambda t: trajectory_kernels.screw_flat_output(
            float(t), float(screw.radius), float(screw.angular_rate),
            float(screw.handedness), float(screw.climb_rate), offset, axis,
            float(screw.attitude_rate), float(screw.attitude_phase), joint_parameters, _K)
    if isinstance(pose_trajectory, WaypointTrajectory):
        times = np.asarray(pose_trajectory.times, float)
        rotations = np.array([RollPitchYaw(rpy).ToRotationMatrix().matrix()
                              for rpy in pose_trajectory.rpy])
        axes, angles = np.zeros((times.size - 1, 3)), np.zeros(times.size - 1)
        for i in range(times.size - 1):   # the geodesic of each segment
            xi = log_so3(rotations[i].T @ rotations[i + 1])
            angles[i] = float(np.linalg.norm(xi))
            if angles[i] >= 1e-12:
                axes[i] = xi / angles[i]
        positions = np.asarray(pose_trajectory.positions, float)
        return lambda t: trajectory_kernels.waypoint_flat_output(
            float(t), times, positions, rotations, axes, angles, joint_parameters, _K)
    # Another trajectory family: its readable jets, packed as the ports.
    return lambda t: _packed(evaluate_flat_output(pose_trajectory, joints, t))


def _packed(flat: FlatOutput) -> np.ndarray:
    return np.concatenate([flat.R_t.derivatives().ravel(), flat.p_t.derivatives().ravel(),
                           flat.r_rest.derivatives().ravel()])
