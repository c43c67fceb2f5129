"""build_quadrotor_diagram(scenario): the quadrotor baseline as its own named Diagram,
under the scenario's conditions (the same plant, initial state, model error, actuators,
lag compensator and disturbance draw as ``build_diagram`` gives the paper platform).

    flat_output_trajectory (logged EE reference)
    quadrotor_reference -> geometric_controller -> [lag_compensator] -> actuators
      -> input_mapping (+ disturbance) -> plant -> feedback
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from drake_aerial.model.plant import add_plant_with_scene_graph
from drake_aerial.quadrotor.config import QuadrotorConfig
from drake_aerial.quadrotor.reference import AXIS_TOLERANCE, check_planar_arm, joint_signs
from drake_aerial.quadrotor.systems import GeometricController, QuadrotorReferenceSource
from drake_aerial.scenario import Scenario, resolve
from drake_aerial.simulation.diagram import (
    ClosedLoopBase, add_actuation, add_loggers, controller_state, hover_trim,
    initial_plant_state, logged_ports)
from drake_aerial.systems.trajectory_source import FlatOutputTrajectorySource
from drake_aerial.validation import BadInputError

DIAGRAM_NAME = "quadrotor_closed_loop"


@dataclass
class QuadrotorClosedLoop(ClosedLoopBase):
    """The built diagram and handles on its parts (``controller`` is the
    GeometricController): ``simulate`` and ``metrics`` run it as the paper's ClosedLoop.
    Its controller does not stop a diverged run (make_simulator monitors it), and it has
    no shape law (no shape diagnostics, no hybrid jumps)."""
    reference: QuadrotorReferenceSource


def axis_tolerance(resolved) -> float:
    """How far (rad) check_planar_arm lets the joint axes and the thrust axis be from
    the planar arm's: a model file's model_file.angle_tolerance (its angles are written
    to a few decimals, its axes read as written), AXIS_TOLERANCE for a model given as
    numbers."""
    loaded = resolved.model.loaded
    return AXIS_TOLERANCE if loaded is None else float(loaded.model_file.angle_tolerance)


def check_level_start(resolved, trim: np.ndarray, tolerance: float) -> None:
    """One-line BadInputError unless the start leaves no weight along joint 1's axis
    (within ``tolerance``: a thrust-only base cannot hold it); ``trim`` is the paper
    platform's hover trim (F0_z1, F0_z1perp, ...)."""
    if abs(trim[0]) <= tolerance * abs(trim[1]):
        return
    p = resolved.controller_parameters
    tilt = math.degrees(math.asin(min(1.0, abs(trim[0]) / (p.total_mass * p.gravity))))
    source, scenario = resolved.source, resolved.scenario
    if source is not None and source.initial_base_rpy != scenario.initial_base_rpy:
        fix = ("it is the robot's own start, on the paper platform's reference; give a "
               "level one (initial_base_rpy: [0, 0, 0] and initial_joints)")
    else:
        fix = "initial_base_rpy must leave it horizontal"
    raise BadInputError(f"the quadrotor baseline starts level (its thrust makes no force "
                        f"along joint 1's axis), but at the start that axis is {tilt:.3g} "
                        f"deg from horizontal: {fix}")


def build_quadrotor_diagram(scenario: Scenario,
                            quadrotor: QuadrotorConfig | None = None) -> QuadrotorClosedLoop:
    if not isinstance(scenario, Scenario):
        raise TypeError(f"build_quadrotor_diagram needs a Scenario, got "
                        f"{type(scenario).__name__}")
    resolved = resolve(scenario)  # frozen: what this diagram is built from
    scenario, parameters = resolved.scenario, resolved.parameters
    quadrotor = (quadrotor or QuadrotorConfig()).validate()
    tolerance = axis_tolerance(resolved)
    check_planar_arm(parameters, tolerance)
    controller_parameters = resolved.controller_parameters
    builder = DiagramBuilder()
    plant, _ = add_plant_with_scene_graph(builder, parameters, url=resolved.model.url,
                                          model_file=resolved.model.loaded)
    q0, v0 = initial_plant_state(resolved)
    plant.SetDefaultPositions(q0)
    # The paper platform's hover trim; a thrust-only base has no force along z1.
    trim = hover_trim(controller_parameters, q0)
    check_level_start(resolved, trim, tolerance)
    trim[0] = 0.0
    pose_trajectory, joints = resolved.pose_trajectory, resolved.joint_references
    source = builder.AddNamedSystem("flat_output_trajectory", FlatOutputTrajectorySource(
        pose_trajectory=pose_trajectory, joint_references=joints))
    reference = builder.AddNamedSystem("quadrotor_reference", QuadrotorReferenceSource(
        parameters=controller_parameters, pose_trajectory=pose_trajectory,
        joint_references=joints, iterations=quadrotor.reference_iterations,
        initial_theta=float(np.sum(joint_signs(parameters) * scenario.initial_joints)),
        axis_tolerance=tolerance))
    controller = builder.AddNamedSystem("geometric_controller", GeometricController(
        controller_parameters=controller_parameters, config=scenario.controller,
        quadrotor=quadrotor, trim=trim))
    state = plant.get_state_output_port()
    builder.Connect(controller_state(builder, resolved, state),
                    controller.GetInputPort("plant_state"))
    builder.Connect(reference.get_output_port(), controller.GetInputPort("reference"))
    actuation = add_actuation(builder, resolved, plant, controller.GetOutputPort("u"),
                              trim=trim)
    logged = logged_ports(state=state, command=controller.GetOutputPort("u"),
                          actuation=actuation, source=source)
    loggers = add_loggers(builder, logged, scenario.log_period)
    diagram = builder.Build()
    diagram.set_name(DIAGRAM_NAME)
    return QuadrotorClosedLoop(
        diagram=diagram, resolved=resolved, plant=plant, reference=reference,
        controller=controller, actuation=actuation, loggers=loggers,
        initial_state=(q0, v0), trim=trim)
