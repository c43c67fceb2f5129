"""The configuration a robot starts in to start exactly on its reference: the flatness
inverse's reference state at t = 0 (what the plan's first row holds)."""

from __future__ import annotations

from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.planning.branches import Branches
from drake_aerial.planning.drake_trajectories import as_joint_references, as_pose_trajectory
from drake_aerial.planning.flatness import flatness_inverse
from drake_aerial.planning.trajectories import evaluate_flat_output


def start_on_reference(parameters: AerialManipulatorParameters, pose_trajectory,
                       joint_references, initial_branches):
    """(R_WB, p_WB, r) of the reference at t = 0: the base attitude and origin and the
    joints r1..rn that put the end effector on the pose trajectory's pose at t = 0 with
    joints 2..n on their references and the base force in span(z1, z1_perp) (Theorem 1).

    ``pose_trajectory``: the end-effector pose (a PoseTrajectory or a Drake PiecewisePose);
    ``joint_references``: the n - 1 references of joints 2..n; ``initial_branches``: the
    (r1a, phi) the reference starts on (flatness.initial_branches of a configuration), or
    a branches.Branches (joint limits considered: branches.reference_branches), as
    planning.plan.compute_plan takes them, so that the start is the plan's first row.
    Raises SingularConfigurationError when the reference is singular at t = 0.

    The reference's velocity at t = 0 is the flat output's: a robot started at rest on a
    moving reference starts with that velocity error."""
    pose = as_pose_trajectory(pose_trajectory)
    joints = as_joint_references(joint_references, parameters.n - 1)
    branches = Branches(*initial_branches)
    flat = evaluate_flat_output(pose, joints, 0.0)
    reference = flatness_inverse(parameters, flat, r1a_branch=branches.r1a,
                                 phi_branch=branches.phi, rest_offsets=branches.rest_offsets)
    return reference.R_WB, reference.p_WB, reference.r


__all__ = ["start_on_reference"]
