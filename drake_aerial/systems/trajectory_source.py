"""FlatOutputTrajectorySource: the desired flat output y1,d(t) and its derivatives."""

from __future__ import annotations

import functools

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aerial.planning.drake_trajectories import as_joint_references, as_pose_trajectory
from drake_aerial.planning.layouts import y1_layout
from drake_aerial.planning.trajectories import FlatOutput, evaluate_flat_output


class FlatOutputTrajectorySource(LeafSystem):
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
    reads). The outputs depend on time only. Each port is one compiled call per time
    (`flat_output`; the first three take their block of it): the inverse reads
    ``y1_derivatives`` at every tick, the loggers the desired pose at their own times. One
    system, not a diagram of one: a nested diagram costs Drake's event and witness
    bookkeeping at every step.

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
        self._flat_output = compiled_flat_output(pose_trajectory, self._joints)
        layout = y1_layout(len(self._joints) + 1)
        time = {self.time_ticket()}
        for name in ("R_WE", "p_WE", "r_rest"):
            block = layout.slice(name)
            self.DeclareVectorOutputPort(
                f"{name}_derivatives", block.stop - block.start,
                functools.partial(self._calc_block, block), prerequisites_of_calc=time)
        self.DeclareVectorOutputPort("y1_derivatives", layout.size, self._calc,
                                     prerequisites_of_calc=time)

    def _calc(self, context, output) -> None:
        output.SetFromVector(self._flat_output(context.get_time()))

    def _calc_block(self, block: slice, context, output) -> None:
        output.SetFromVector(self._flat_output(context.get_time())[block])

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
