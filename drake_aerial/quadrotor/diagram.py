"""build_quadrotor_diagram(scenario): the quadrotor baseline as its own named Diagram,
under the scenario's conditions (the same plant, initial state, model error, actuators,
lag compensator, disturbance draw and sensors as ``build_diagram`` gives the paper
platform: with ``sensors`` its controller reads the same estimator's estimate).

    flat_output_trajectory (logged EE reference)
    quadrotor_reference -> geometric_controller -> [lag_compensator] -> actuators
      -> input_mapping (+ disturbance) -> plant -> feedback
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from drake_aerial.loop.actuators import Actuation
from drake_aerial.loop.base_frame import BASE_FRAME
from drake_aerial.loop.builder import LoopBuilder
from drake_aerial.loop.plant import add_plant, hover_trim
from drake_aerial.loop.reference import FLAT_OUTPUT
from drake_aerial.loop.registry import ACTUATION, build_loop
from drake_aerial.loop.sensing import SENSING
from drake_aerial.loop.step import Step, always
from drake_aerial.quadrotor.config import QuadrotorConfig
from drake_aerial.quadrotor.reference import (
    AXIS_TOLERANCE, check_planar_arm, held_arm, held_note, joint_signs)
from drake_aerial.quadrotor.systems import GeometricController, QuadrotorReferenceSource
from drake_aerial.scenario import Scenario, resolve
from drake_aerial.simulation.diagram import ClosedLoopBase
from drake_aerial.validation import BadInputError

DIAGRAM_NAME = "quadrotor_closed_loop"


@dataclass
class QuadrotorClosedLoop(ClosedLoopBase):
    """The built diagram and handles on its parts (``controller`` is the
    GeometricController): ``simulate`` and ``metrics`` run it as the paper's ClosedLoop.
    Its controller does not stop a diverged run (make_simulator monitors it), and it has
    no shape law (no shape diagnostics, no hybrid jumps)."""
    reference: QuadrotorReferenceSource
    #: The joints out of the arm's plane the baseline holds (quadrotor.held_joints).
    held: tuple = ()
    #: One line per change the baseline makes to the scenario's robot (the ideal wrench
    #: for a rotor platform's rotors, the joints held).
    notes: tuple = ()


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


def _add_plant(loop, scenario) -> None:
    """The plant without the features' additions (no world, no rotors drawn), and the
    paper platform's hover trim, on a thrust-only base: no force along z1."""
    add_plant(loop, with_additions=False)
    resolved = loop.resolved
    trim = hover_trim(resolved.controller_parameters, loop.parts["initial_state"][0])
    check_level_start(resolved, trim, axis_tolerance(resolved))
    trim[0] = 0.0
    loop.parts["trim"] = trim


def _controller(quadrotor: QuadrotorConfig):
    def add(loop, scenario) -> None:
        """quadrotor_reference -> geometric_controller on controller_state; publishes
        command (logged) and actuator_command."""
        resolved = loop.resolved
        parameters = resolved.controller_parameters
        arm = loop.parts["held_arm"]
        reference = loop.add("quadrotor_reference", QuadrotorReferenceSource(
            parameters=parameters, pose_trajectory=resolved.pose_trajectory,
            joint_references=resolved.joint_references,
            iterations=quadrotor.reference_iterations,
            initial_theta=float(np.sum(joint_signs(arm.parameters) * np.asarray(
                scenario.initial_joints, float)[list(arm.flown)])),
            axis_tolerance=axis_tolerance(resolved)))
        controller = loop.add("geometric_controller", GeometricController(
            controller_parameters=parameters, config=scenario.controller,
            quadrotor=quadrotor, trim=loop.parts["trim"]))
        loop.subscribe("controller_state", controller.GetInputPort("plant_state"))
        loop.connect(reference.get_output_port(), controller.GetInputPort("reference"))
        loop.publish("command", controller.GetOutputPort("u"))
        loop.publish("actuator_command", controller.GetOutputPort("u"))
        loop.log("command")
    return Step("quadrotor_controller", always, add)


def on_its_own_actuators(resolved):
    """The resolved scenario the baseline flies: a rotor platform's rotors (tilted to make
    the paper platform's 2-D force) replaced by the ideal wrench, a quadrotor-type base's
    thrust along its z and full torque, behind the scenario's actuator lag and delay
    (docs/user_guide.md, "compare"); any other as it is."""
    if resolved.platform is None:
        return resolved
    return dataclasses.replace(resolved, platform=None)


def ideal_wrench_note(resolved) -> str | None:
    """One line saying that the baseline flies the ideal wrench, for a rotor platform."""
    if resolved.platform is None:
        return None
    return ("the quadrotor baseline flies the ideal wrench (one thrust along its z, full "
            "torque) behind the scenario's actuator lag and delay, not the platform's "
            f"{len(resolved.platform.rotors)} rotors, tilted to make the paper platform's "
            "2-D force: through them its attitude law lacks the roll and pitch torque")


def build_quadrotor_diagram(scenario: Scenario,
                            quadrotor: QuadrotorConfig | None = None) -> QuadrotorClosedLoop:
    if not isinstance(scenario, Scenario):
        raise TypeError(f"build_quadrotor_diagram needs a Scenario, got "
                        f"{type(scenario).__name__}")
    given = resolve(scenario)
    resolved = on_its_own_actuators(given)  # frozen: what this diagram is built from
    quadrotor = (quadrotor or QuadrotorConfig()).validate()
    arm = held_arm(resolved.parameters, resolved.joint_references, axis_tolerance(resolved))
    check_planar_arm(arm.parameters, axis_tolerance(resolved))
    loop = LoopBuilder(DiagramBuilder(), resolved)
    loop.parts["held_arm"] = arm
    loggers = build_loop(loop, (Step("plant", always, _add_plant), FLAT_OUTPUT,
                                _controller(quadrotor), SENSING, BASE_FRAME, *ACTUATION))
    diagram = loop.builder.Build()
    diagram.set_name(DIAGRAM_NAME)
    parts = loop.parts
    return QuadrotorClosedLoop(
        diagram=diagram, resolved=resolved, plant=parts["plant"],
        reference=parts["quadrotor_reference"], controller=parts["geometric_controller"],
        actuation=Actuation.of(loop), loggers=loggers, initial_state=parts["initial_state"],
        trim=parts["trim"], held=arm.held, notes=tuple(note for note in (
            ideal_wrench_note(given), held_note(arm, resolved.names.joints))
            if note is not None))
