"""The loop's registry: the steps of the paper's closed loop and its optional features,
in the order their systems are added. A feature is one module, one Scenario field and
one line here (docs/design.md, "Adding a feature")."""

from __future__ import annotations

from drake_aerial.loop import step
from drake_aerial.loop.actuators import ACTUATORS, INPUT_MAPPING, Actuation
from drake_aerial.loop.base_frame import BASE_FRAME
from drake_aerial.loop.builder import LoopBuilder
from drake_aerial.loop.compensation import COMPENSATION
from drake_aerial.loop.contact import CONTACT
from drake_aerial.loop.controller import CONTROLLER
from drake_aerial.loop.disturbance import DISTURBANCE
from drake_aerial.loop.force_task import FORCE_TASK
from drake_aerial.loop.joint_stops import JOINT_STOPS
from drake_aerial.loop.lag_compensation import LAG_COMPENSATION
from drake_aerial.loop.meshcat import MESHCAT
from drake_aerial.loop.plant import PLANT
from drake_aerial.loop.reference import FLAT_OUTPUT, FLATNESS_INVERSE
from drake_aerial.loop.rotors import ROTORS
from drake_aerial.loop.sensing import SENSING

#: Everything between the controller's command and the plant: shared by the paper's
#: closed loop, the quadrotor baseline's and the benchmark's floor.
ACTUATION = (
    LAG_COMPENSATION,   # the lead-lag ahead of the actuators
    ACTUATORS,          # delay and lag
    DISTURBANCE,        # the random disturbance
    INPUT_MAPPING,      # (F0, tau0, tau_r) + disturbance -> the plant's inputs
    ROTORS,             # the rotor platform: allocation, motors, the rotors' Propeller
)

#: The paper's closed loop (Fig. 3) with every optional feature, in order.
CLOSED_LOOP = (
    PLANT,              # the plant and its SceneGraph, the start, the hover trim
    CONTACT,            # walls, pipes and a tool; the wrist sensor
    FLAT_OUTPUT,        # y1,d(t)
    FLATNESS_INVERSE,   # y1 -> y2 (Proposition 1, Theorem 1)
    CONTROLLER,         # the cascade (39) -> (27)
    FORCE_TASK,         # the normal force loop on y1
    SENSING,            # sensors and the estimator in place of the true state
    BASE_FRAME,         # the state of the controller's base frame C
    *ACTUATION,
    JOINT_STOPS,        # spring-damper stops at the joint limits
    COMPENSATION,       # the wrench observer, fed forward or read by the force loop
    MESHCAT,            # the run drawn in Meshcat
)


def build_loop(loop: LoopBuilder, steps=CLOSED_LOOP) -> dict:
    """Applies ``steps`` to ``loop``; returns its loggers ({name: VectorLogSink})."""
    step.apply(loop, steps)
    return loop.add_loggers()


def check_features(scenario, model) -> None:
    """The interaction checks of every step of the closed loop (Scenario.validate)."""
    step.check(CLOSED_LOOP, scenario, model)


def add_actuation(builder, resolved, plant, command, trim=None) -> Actuation:
    """command -> [lag_compensator] -> actuators -> input_mapping (+ disturbance) ->
    plant, and with a platform the rotors (ACTUATION), into a DiagramBuilder that holds
    ``plant`` (no loggers). Their states default to ``trim`` when given. The benchmark's
    floor (the closed loop's actuation on a replayed command) is built so."""
    loop = LoopBuilder(builder, resolved)
    loop.parts.update(plant=plant, trim=trim)
    loop.publish("body_poses", plant.get_body_poses_output_port())
    loop.publish("command", command)
    loop.publish("actuator_command", command)
    step.apply(loop, ACTUATION)
    return Actuation.of(loop)
