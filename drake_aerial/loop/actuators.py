"""The actuation's core steps: the actuators (delay, lag) on actuator_command, and the
input mapping from their output (and the disturbance) to the plant's input ports; and
Actuation, the handles on everything between the command and the plant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_aerial.loop.step import Step, always
from drake_aerial.model.layouts import command_layout, disturbance_layout
from drake_aerial.systems.actuators import Actuators
from drake_aerial.systems.input_mapping import InputMapping
from drake_aerial.systems.lag_compensator import set_trim


def _add_actuators(loop, scenario) -> None:
    """``actuators`` (LoopOptions.actuators) on actuator_command, started at the trim;
    publishes their output as actuated and as applied (the u the plant receives, logged:
    a rotor platform replaces it)."""
    actuators = loop.add("actuators", Actuators(
        config=loop.options.actuators, size=command_layout(loop.resolved.n).size,
        control_period=scenario.controller.control_period, trim=loop.parts.get("trim")))
    loop.connect(loop.port("actuator_command"), actuators.GetInputPort("command"))
    loop.publish("actuated", actuators.GetOutputPort("applied"))
    loop.publish("applied", actuators.GetOutputPort("applied"))
    loop.log("applied")


def ideal_input_mapping(loop):
    """The ideal wrench: InputMapping of u (the actuators' output) and the disturbance."""
    resolved = loop.resolved
    return InputMapping(plant=loop.parts["plant"], parameters=resolved.parameters,
                        base_body=resolved.names.base_body, p_BC=resolved.p_BC)


def _add_input_mapping(loop, scenario) -> None:
    """``input_mapping`` (LoopOptions.input_mapping, by default the ideal wrench's), each
    of its inputs wired to the bus entry of its name (u: actuated), the disturbance a zero
    source named ``disturbance`` when no feature publishes one (it is logged either way);
    its outputs drive the plant."""
    loop.port_or_zero("disturbance", disturbance_layout(loop.resolved.n).size, "disturbance")
    mapping = loop.add("input_mapping",
                       (loop.options.input_mapping or ideal_input_mapping)(loop))
    loop.subscribe_inputs(mapping, rename={"u": "actuated"})
    plant = loop.parts["plant"]
    loop.connect(mapping.GetOutputPort("applied_spatial_force"),
                 plant.get_applied_spatial_force_input_port())
    loop.connect(mapping.GetOutputPort("actuation"), plant.get_actuation_input_port())
    loop.log("disturbance")


ACTUATORS = Step("actuators", always, _add_actuators)
INPUT_MAPPING = Step("input_mapping", always, _add_input_mapping)


@dataclass
class Actuation:
    """Everything between the commanded u and the plant's input ports."""
    compensator: object      # the lag compensator's LinearSystem, or None
    actuators: Actuators
    disturbance: object      # what feeds the input mapping's disturbance
    mapping: object          # InputMapping, or RotorInputMapping with a platform
    applied: object          # the output port of the u the plant receives
    rotors: object = None    # the rotor platform's handles (loop.rotors), or None

    @staticmethod
    def of(loop) -> "Actuation":
        """The handles of a LoopBuilder's built actuation."""
        parts = loop.parts
        return Actuation(compensator=parts.get("lag_compensator"),
                         actuators=parts["actuators"], disturbance=parts["disturbance"],
                         mapping=parts["input_mapping"], applied=loop.port("applied"),
                         rotors=parts.get("rotors"))

    def set_trim(self, root_context, trim: np.ndarray) -> None:
        """Starts the compensator and the actuators at ``trim`` (nothing drops at t = 0)."""
        if self.compensator is not None:
            set_trim(self.compensator, root_context, trim)
        self.actuators.SetTrim(root_context, trim)
        if self.rotors is not None:
            self.rotors.set_trim(root_context, np.asarray(trim, dtype=float))
