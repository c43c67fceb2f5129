"""FlatOutputTrajectorySource: the desired flat output y1,d(t) and its derivatives."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer

from drake_aerial.planning.drake_trajectories import as_joint_references, as_pose_trajectory
from drake_aerial.planning.layouts import y1_layout
from drake_aerial.planning.trajectories import FlatOutput, evaluate_flat_output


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

    ``pose_trajectory``: a `PoseTrajectory` (a shipped family: `ScrewTrajectory`,
    `WaypointTrajectory`, `PoseKnots`; a `DrakePoseTrajectory`: a position trajectory with
    a rotation trajectory) or a Drake `PiecewisePose`. ``joint_references``:
    `JointTrajectory` (e.g. `JointReference`) or 1 x 1 Drake `Trajectory` entries, or one
    (n - 1) x 1 `Trajectory`.
    """

    def __init__(self, *, pose_trajectory, joint_references):
        super().__init__()
        pose_trajectory = as_pose_trajectory(pose_trajectory).validate()
        self._pose = pose_trajectory
        self._joints = [j.validate() for j in as_joint_references(joint_references)]
        n_rest = len(self._joints)
        builder = DiagramBuilder()
        packed = builder.AddNamedSystem("flat_output", PackedFlatOutput(
            pose_trajectory=pose_trajectory, joint_references=self._joints))
        self._flat_output = packed.flat_output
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

    @property
    def flat_output(self):
        """t -> ``y1_derivatives`` at time t, without a context: the port's own compiled
        call (the fused controller's reference)."""
        return self._flat_output

    @property
    def screw_arguments(self):
        """(screw, joints): the arguments of `trajectory_kernels.screw_flat_output_packed`
        when the pose is a ScrewTrajectory and the joints sinusoids (what the fused
        controller's tick calls within its own compiled call), else None."""
        kernel_arguments = getattr(self._pose, "kernel_arguments", None)
        return None if kernel_arguments is None else kernel_arguments(self._joints)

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

    @property
    def flat_output(self):
        """t -> the port's value (the compiled call)."""
        return self._compiled


def compiled_flat_output(pose_trajectory, joints: list):
    """t -> the packed ports [R_WE, p_WE, r2..rn] (derivatives 0..FLAT_ORDER): the pose
    kind's compiled form (`PoseTrajectory.compiled_flat_output`: one call for the shipped
    parametric families, a few for Drake piecewise polynomials and slerps), else its
    readable jets."""
    compiled = pose_trajectory.compiled_flat_output(joints)
    if compiled is not None:
        return compiled
    return lambda t: _packed(evaluate_flat_output(pose_trajectory, joints, t))


def _packed(flat: FlatOutput) -> np.ndarray:
    return y1_layout(flat.r_rest.shape[-1] + 1).pack(
        flat.R_t.derivatives(), flat.p_t.derivatives(), flat.r_rest.derivatives())
