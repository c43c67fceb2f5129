"""A robot's own defaults: what a model-file scenario that gives no gains flies.

The paper's gains are tuned for its example; another robot (a 5-joint arm with a 22 g
wrist) diverges on them, its start and the paper's screw mean nothing for it. When a
scenario's model is a model file and the scenario gives no controller gains, the run
takes, for each of these the scenario does not give:

- the start: the joints at 0 (moved into their limits), then, once the trajectory is
  known, the reference's configuration at t = 0 (the plan's first row), at rest;
- the trajectory: a screw like the paper's sized to the arm's reach around the start
  pose, its joint references inside the limits (planning.default_trajectory);
- the gains: the paper's (the `paper` scenario's), the shape law's scaled to the robot's
  channel inertias at its start so that every closed-loop pole is the paper's
  (control.gain_scaling).

Everything is in the controller's base frame C; the start's base origin is returned in
the file's base frame B (the plant's state).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.gain_scaling import scaled_gains
from drake_aerial.model.plant import StateLayout
from drake_aerial.model.parameters import AerialManipulatorParameters, paper_parameters
from drake_aerial.planning.branches import limit_bounds, reference_branches
from drake_aerial.planning.default_trajectory import PAPER_START_JOINTS, default_trajectory
from drake_aerial.planning.start import start_on_reference
from drake_aerial.planning.trajectories import evaluate_flat_output

#: How far inside a finite limit a default start joint sits (rad).
START_MARGIN = 0.1
#: The paper example's start (its section IV): base at (1, 0, 0), level.
PAPER_START = (np.eye(3), np.array([1.0, 0.0, 0.0]))


@dataclass
class RobotDefaults:
    """The fields a model-file scenario without gains takes from its robot (None: the
    scenario's own), and one line per choice for the commands' summaries."""
    controller: ControllerConfig | None = None
    trajectory: object = None
    joint_references: list | None = None
    initial_base_position: list | None = None
    initial_base_rpy: list | None = None
    initial_joints: list | None = None
    notes: tuple = ()


def start_joints(n: int, joint_limits=()) -> np.ndarray:
    """Joints at 0, each moved into its finite limits (START_MARGIN inside; the middle of
    a range narrower than twice the margin)."""
    joints = np.zeros(n)
    for j, limit in enumerate(joint_limits):
        lower, upper = limit_bounds(limit)
        if upper - lower <= 2 * START_MARGIN:
            joints[j] = 0.5 * (lower + upper)
        else:
            joints[j] = min(max(0.0, lower + START_MARGIN), upper - START_MARGIN)
    return joints


def robot_defaults(parameters: AerialManipulatorParameters, *, joint_limits, p_BC,
                   reference_config: ControllerConfig, trajectory, joint_references,
                   R_WB, p_WB, initial_joints, given: set) -> RobotDefaults:
    """The defaults of a robot of ``parameters`` (module docstring) for what ``given``
    (the dotted paths of the scenario's fields given in its YAML) leaves out. ``R_WB``,
    ``p_WB`` (the file's base frame B), ``initial_joints``, ``trajectory`` and
    ``joint_references`` are the scenario's; ``p_BC`` the controller's base frame in B
    (None: C is B); ``reference_config`` the paper's gains."""
    out, notes = RobotDefaults(), []
    p_BC = np.zeros(3) if p_BC is None else np.asarray(p_BC, float)
    R_WB = np.asarray(R_WB, float)
    start_given = any(f in given for f in ("initial_base_position", "initial_base_rpy",
                                           "initial_joints"))
    joints = (np.asarray(initial_joints, float) if "initial_joints" in given
              else start_joints(parameters.n, joint_limits))
    p_WC = np.asarray(p_WB, float) + R_WB @ p_BC
    if "trajectory" not in given:
        trajectory, references = default_trajectory(parameters, (R_WB, p_WC), joints,
                                                    joint_limits)
        out.trajectory = trajectory
        notes.append(f"no trajectory given: the robot's own screw (radius "
                     f"{trajectory.radius:.3g} m around the end effector's start pose)")
        if "joint_references" not in given:
            out.joint_references = joint_references = references
    if not start_given:
        branches = reference_branches(
            parameters, R_WB, joints, joint_limits,
            lambda: evaluate_flat_output(trajectory, joint_references, 0.0))
        R_WB, p_WC, joints = start_on_reference(parameters, trajectory, joint_references,
                                                branches)
        joints = np.asarray(joints, float)
        out.initial_base_position = [float(x) for x in p_WC - R_WB @ p_BC]
        out.initial_base_rpy = [float(x) for x in
                                RollPitchYaw(RotationMatrix(R_WB)).vector()]
        out.initial_joints = [float(x) for x in joints]
        notes.append("no start given: the start on the reference (the plan's "
                     "configuration at t = 0), at rest")
    q = StateLayout.make_q(R_WB, p_WC, joints)
    q_paper = StateLayout.make_q(*PAPER_START, PAPER_START_JOINTS)
    out.controller = scaled_gains(parameters, q, paper_parameters(), q_paper,
                                  reference_config)
    notes.append(f"no gains given: the paper's, the shape law's scaled to this robot "
                 f"(k_xi {out.controller.k_xi:.3g}, k_r "
                 f"{', '.join(f'{k:.3g}' for k in out.controller.k_r)} N m/rad)")
    out.notes = tuple(notes)
    return out


__all__ = ["RobotDefaults", "robot_defaults", "start_joints"]
