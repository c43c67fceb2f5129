"""FlatOutputTrajectorySource: the desired flat output y1,d(t) and its derivatives."""

from __future__ import annotations

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer

from drake_aerial.math.so3 import log_so3
from drake_aerial.planning import trajectory_kernels
from drake_aerial.planning.drake_trajectories import (
    DrakeJointReference, DrakePoseTrajectory, DrakeTrajectory, JointKnots, as_joint_references,
    as_pose_trajectory)
from drake_aerial.planning.layouts import DERIVATIVE_COUNT, y1_layout
from drake_aerial.planning.trajectories import (
    FlatOutput, JointReference, ScrewTrajectory, WaypointTrajectory,
    evaluate_flat_output)



class FlatOutputTrajectorySource(Diagram):
    """The end-effector pose and joints r2..rn to track, with derivatives 0..4.

    .. pydrake_system::

        name: FlatOutputTrajectorySource
        output_ports:
        - R_WE_derivatives
        - p_WE_derivatives
        - r_rest_derivatives
        - y1_derivatives

    Each of the first three ports stacks [x, x', x'', x''', x''''] of its quantity (R_WE
    row-major); ``y1_derivatives`` is the three, concatenated (what the FlatnessInverse
    reads). The outputs depend on time only. Inside, one Python system (``flat_output``,
    a PackedFlatOutput: one compiled call per time) computes ``y1_derivatives`` and
    Drake's Demultiplexer (``split``) cuts it apart: one Python callback per time, not
    one per port.

    ``pose_trajectory``: a shipped family (`ScrewTrajectory`, `WaypointTrajectory`,
    `DrakeTrajectory`), a Drake `PiecewisePose` or a `DrakePoseTrajectory` (a position
    trajectory with a rotation trajectory). ``joint_references``: `JointReference` or 1 x 1
    Drake `Trajectory` entries, or one (n - 1) x 1 `Trajectory`.
    """

    def __init__(self, *, pose_trajectory, joint_references):
        super().__init__()
        pose_trajectory = as_pose_trajectory(pose_trajectory).validate()
        self._pose = pose_trajectory
        self._joints = [j.validate() if hasattr(j, "validate") else j
                        for j in as_joint_references(joint_references)]
        n_rest = len(self._joints)
        builder = DiagramBuilder()
        packed = builder.AddNamedSystem("flat_output", PackedFlatOutput(
            pose_trajectory=pose_trajectory, joint_references=self._joints))
        layout = y1_layout(n_rest + 1)
        sizes = layout.block_sizes()[:3 if n_rest else 2]
        split = builder.AddNamedSystem("split", Demultiplexer(sizes))
        builder.Connect(packed.get_output_port(), split.get_input_port())
        builder.ExportOutput(split.get_output_port(0), "R_WE_derivatives")
        builder.ExportOutput(split.get_output_port(1), "p_WE_derivatives")
        if n_rest:
            builder.ExportOutput(split.get_output_port(2), "r_rest_derivatives")
        else:  # a one-joint arm has no r2..rn (and a Demultiplexer no empty output)
            none = builder.AddNamedSystem("no_rest_joints", ConstantVectorSource(np.zeros(0)))
            builder.ExportOutput(none.get_output_port(), "r_rest_derivatives")
        builder.ExportOutput(packed.get_output_port(), "y1_derivatives")
        builder.BuildInto(self)

    def evaluate(self, t: float) -> FlatOutput:
        """y1,d at time t, without a context (the readable definition, on jets)."""
        return evaluate_flat_output(self._pose, self._joints, t)


class PackedFlatOutput(LeafSystem):
    """FlatOutputTrajectorySource's three outputs packed as one port, ``y1_derivatives`` =
    [R_WE, p_WE, r2..rn] derivatives 0..4: one compiled call per time.

    .. pydrake_system::

        name: PackedFlatOutput
        output_ports:
        - y1_derivatives
    """

    def __init__(self, *, pose_trajectory, joint_references: list):
        super().__init__()
        self._compiled = compiled_flat_output(pose_trajectory, list(joint_references))
        size = y1_layout(len(joint_references) + 1).size
        self.DeclareVectorOutputPort("y1_derivatives", size,
                                     self._calc, prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output) -> None:
        output.SetFromVector(self._compiled(context.get_time()))


def compiled_flat_output(pose_trajectory, joints: list):
    """t -> the packed ports [R_WE, p_WE, r2..rn] (derivatives 0..FLAT_ORDER) as compiled
    calls: one (`trajectory_kernels`) for the shipped parametric families, a few
    (`drake_trajectory_kernels`) for Drake piecewise polynomials and slerps; any other
    trajectory through its readable jets."""
    drake_pose = (pose_trajectory.to_drake() if isinstance(pose_trajectory, DrakeTrajectory)
                  else pose_trajectory)
    if isinstance(drake_pose, DrakePoseTrajectory):
        pose, joint_block = drake_pose.compiled(), _compiled_joints(joints)
        if pose is not None and joint_block is not None:
            def packed(t):
                R, p = pose(float(t))
                return np.concatenate((R.ravel(), p.ravel(), joint_block(float(t)).ravel()))
            return packed
    if not all(isinstance(j, JointReference) for j in joints):
        return lambda t: _packed(evaluate_flat_output(pose_trajectory, joints, t))
    joint_parameters = _sinusoid_parameters(joints)
    if isinstance(pose_trajectory, ScrewTrajectory):
        screw = pose_trajectory
        axis = np.asarray(screw.attitude_axis, float)
        axis = axis / np.linalg.norm(axis)
        offset = np.asarray(screw.offset, float)
        return lambda t: trajectory_kernels.screw_flat_output(
            float(t), float(screw.radius), float(screw.angular_rate),
            float(screw.handedness), float(screw.climb_rate), offset, axis,
            float(screw.attitude_rate), float(screw.attitude_phase), joint_parameters,
            DERIVATIVE_COUNT)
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
            float(t), times, positions, rotations, axes, angles, joint_parameters,
            DERIVATIVE_COUNT)
    # Another trajectory family: its readable jets, packed as the ports.
    return lambda t: _packed(evaluate_flat_output(pose_trajectory, joints, t))


def _compiled_joints(joints: list):
    """t -> r2..rn derivatives (K, n - 1) as compiled calls (sinusoid references and
    piecewise-polynomial ones), or None if some joint has no compiled form."""
    if all(isinstance(joint, JointReference) for joint in joints):  # one call for all
        parameters = _sinusoid_parameters(joints)
        return lambda t: trajectory_kernels.joint_references(t, parameters, DERIVATIVE_COUNT)
    blocks = []
    for joint in joints:
        if isinstance(joint, JointReference):
            parameters = _sinusoid_parameters([joint])
            blocks.append(lambda t, parameters=parameters: trajectory_kernels.joint_references(
                t, parameters, DERIVATIVE_COUNT))
            continue
        drake_joint = joint.to_drake() if isinstance(joint, JointKnots) else joint
        block = drake_joint.compiled() if isinstance(drake_joint, DrakeJointReference) else None
        if block is None:
            return None
        blocks.append(block)
    return lambda t: np.concatenate([block(t) for block in blocks], axis=1)


def _sinusoid_parameters(joints: list) -> np.ndarray:
    """(n - 1, 4) = (value, amplitude, frequency, phase) per JointReference."""
    return np.array([[j.value, j.amplitude, j.frequency, j.phase] for j in joints],
                    float).reshape(len(joints), 4)


def _packed(flat: FlatOutput) -> np.ndarray:
    return y1_layout(flat.r_rest.shape[-1] + 1).pack(
        flat.R_t.derivatives(), flat.p_t.derivatives(), flat.r_rest.derivatives())
