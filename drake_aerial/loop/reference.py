"""The reference steps: the flat output y1,d(t) (``flat_output_trajectory``) and the
flatness inverse (Proposition 1, Theorem 1: y1 -> y2, ``flatness_inverse``)."""

from __future__ import annotations

from drake_aerial.control.config import Implementation
from drake_aerial.loop.step import Step, always
from drake_aerial.planning.branches import reference_branches
from drake_aerial.planning.trajectories import evaluate_flat_output
from drake_aerial.systems.flatness_inverse import FlatnessInverse
from drake_aerial.systems.trajectory_source import FlatOutputTrajectorySource


def _add_flat_output(loop, scenario) -> None:
    """Publishes y1_derivatives (a force loop replaces it) and the desired end-effector
    pose, which is logged."""
    resolved = loop.resolved
    source = loop.add("flat_output_trajectory", FlatOutputTrajectorySource(
        pose_trajectory=resolved.pose_trajectory,
        joint_references=resolved.joint_references))
    loop.publish("y1_derivatives", source.GetOutputPort("y1_derivatives"))
    loop.log("R_WE_desired", source.GetOutputPort("R_WE_derivatives"))
    loop.log("p_WE_desired", source.GetOutputPort("p_WE_derivatives"))


def _add_inverse(loop, scenario) -> None:
    """Reads the final y1_derivatives; publishes y2_derivatives. r1a,d and phi start on
    the branches nearest the actual configuration, every joint with limits on the branch
    inside them (planning.branches); the shape law starts on the same phi (part
    initial_phi)."""
    resolved = loop.resolved
    pose_trajectory, references = resolved.flat_output
    branches = reference_branches(
        resolved.parameters, resolved.initial_rotation, scenario.initial_joints,
        resolved.joint_limits, lambda: evaluate_flat_output(pose_trajectory, references, 0.0))
    loop.parts["initial_phi"] = branches.phi
    if loop.scenario.controller.implementation == Implementation.FUSED:
        # The fused controller runs the inverse itself (loop.controller) and publishes
        # y2_derivatives.
        loop.parts["reference_branches"] = branches
        return
    inverse = loop.add("flatness_inverse", FlatnessInverse(
        parameters=resolved.controller_parameters, initial_r1a=branches.r1a,
        initial_phi=branches.phi, rest_offsets=branches.rest_offsets))
    loop.subscribe("y1_derivatives", inverse.GetInputPort("y1_derivatives"))
    loop.publish("y2_derivatives", inverse.GetOutputPort("y2_derivatives"))


FLAT_OUTPUT = Step("flat_output", always, _add_flat_output)
FLATNESS_INVERSE = Step("flatness_inverse", always, _add_inverse)
