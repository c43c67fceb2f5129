"""Feature: the rotor platform (docs/design.md, "The rotor platform"): the motors are the
base's actuators, so the actuators keep their delay and lose their lag, the lag
compensator acts on tau_r only, the locked law holds its integral outside the thrust
envelope, and the input mapping is the rotors' Propeller; between them command_split,
rotor_allocation, motors, joint_lag and applied_input."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from drake_aerial.loop.step import Step
from drake_aerial.model.layouts import command_layout
from drake_aerial.model.rotor_visuals import add_rotor_visuals
from drake_aerial.model.rotors import WRENCH_SIZE
from drake_aerial.systems.actuators import delay_steps, first_order_lag
from drake_aerial.systems.rotors import (
    RotorAllocation, RotorInputMapping, make_allocator, motors)


@dataclass
class RotorActuation:
    """The rotor platform's systems between the delayed command and the plant."""
    allocation: RotorAllocation
    motors: object       # the motors' LinearSystem, or None (instantaneous)
    joint_lag: object    # the joint torques' lag (LinearSystem), or None
    applied: object      # the output port of the applied u: B (motor thrusts), tau_r

    def set_trim(self, root_context, trim: np.ndarray) -> None:
        """The motors at the hover thrusts of ``trim``, the joint lag at its tau_r."""
        self.allocation.set_start(
            self.allocation.GetMyMutableContextFromRoot(root_context), trim[:WRENCH_SIZE])
        if self.motors is not None:
            thrusts = self.allocation.allocator.allocate(trim[:WRENCH_SIZE]).thrusts
            self.motors.GetMyMutableContextFromRoot(root_context).SetContinuousState(thrusts)
        if self.joint_lag is not None:
            self.joint_lag.GetMyMutableContextFromRoot(root_context).SetContinuousState(
                trim[WRENCH_SIZE:])


def _rotor_mapping(loop) -> RotorInputMapping:
    resolved = loop.resolved
    return RotorInputMapping(plant=loop.parts["plant"], parameters=resolved.parameters,
                             platform=resolved.platform, base_body=resolved.names.base_body,
                             p_BC=resolved.p_BC)


def _configure(loop, platform) -> None:
    options = loop.options
    # The motors are the base's actuators: no lag, and no lead, on F0 and tau0.
    options.actuators = options.actuators.without_lag()
    options.lead_channels = np.arange(command_layout(loop.resolved.n).size) >= WRENCH_SIZE
    options.anti_windup = True  # conditional integration (docs/design.md)
    options.input_mapping = _rotor_mapping
    loop.add_to_plant(lambda plant, names: add_rotor_visuals(plant, platform,
                                                             names.base_body))


def _add(loop, platform) -> None:
    """From actuated (the delayed command) to the thrusts and tau_r the input mapping
    reads. With the actuators' delay, rotor_allocation samples (F0, tau0) before the delay
    (actuator_command) and holds the delayed thrusts itself (RotorAllocation: the same
    values, once per tick); the joint torques take the delayed command. Publishes
    allocation_status (the locked law's anti-windup reads it), replaces applied by the
    motors' wrench and the lagged joint torques, logs the thrusts."""
    resolved, scenario = loop.resolved, loop.scenario
    n, period = resolved.n, scenario.controller.control_period
    trim = loop.parts.get("trim")
    trim = None if trim is None else np.asarray(trim, dtype=float)
    split = loop.add("command_split", Demultiplexer([WRENCH_SIZE, n]))
    allocator = make_allocator(platform, resolved.parameters)
    actuators = loop.options.actuators  # what the actuators step builds
    steps = delay_steps(actuators.delay, period) if actuators.has_delay and period > 0 else 0
    allocation = loop.add("rotor_allocation", RotorAllocation(
        allocator, period=period, delay_steps=steps,
        start=None if trim is None else trim[:WRENCH_SIZE]))
    loop.connect(loop.port("actuated"), split.get_input_port())
    if steps:
        sampled = loop.add("command_sample", Demultiplexer([WRENCH_SIZE, n]))
        loop.connect(loop.port("actuator_command"), sampled.get_input_port())
        loop.connect(sampled.get_output_port(0), allocation.get_input_port())
    else:
        loop.connect(split.get_output_port(0), allocation.get_input_port())
    thrusts, motor_system = allocation.GetOutputPort("thrusts"), None
    if not platform.instantaneous_motors:
        hover = None if trim is None else allocator.allocate(trim[:WRENCH_SIZE]).thrusts
        motor_system = loop.add("motors", motors(platform.time_constants(), start=hover))
        loop.connect(thrusts, motor_system.get_input_port())
        thrusts = motor_system.get_output_port()
        loop.log("rotor_thrusts", thrusts)
    joints, joint_lag = split.get_output_port(1), None
    if scenario.actuators.has_lag:
        joint_lag = loop.add("joint_lag", first_order_lag(
            time_constant=scenario.actuators.lag_time_constant, size=n))
        if trim is not None:
            joint_lag.configure_default_state(trim[WRENCH_SIZE:])
        loop.connect(joints, joint_lag.get_input_port())
        joints = joint_lag.get_output_port()
    # The applied u, for the logs: the motors' wrench and the lagged joint torques.
    wrench = loop.add("rotor_wrench", MatrixGain(allocator.B))
    applied = loop.add("applied_input", Multiplexer([WRENCH_SIZE, n]))
    loop.connect(thrusts, wrench.get_input_port())
    loop.connect(wrench.get_output_port(), applied.get_input_port(0))
    loop.connect(joints, applied.get_input_port(1))
    loop.publish("thrusts", thrusts)
    loop.publish("tau_r", joints)
    loop.publish("allocation_status", allocation.GetOutputPort("status"))
    loop.replace("applied", applied.get_output_port())
    loop.log("rotor_thrust_commands", allocation.GetOutputPort("thrusts"))
    loop.log("allocation_status")
    loop.parts["rotors"] = RotorActuation(allocation=allocation, motors=motor_system,
                                          joint_lag=joint_lag,
                                          applied=applied.get_output_port())


#: Absent without a platform (the ideal wrench).
ROTORS = Step("rotors", lambda loop: loop.resolved.platform, _add, configure=_configure)
