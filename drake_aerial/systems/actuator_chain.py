"""The actuator chain between a commanded u and what the actuators apply: the lag
compensator (when the scenario has one) and the actuators (delay, lag), started at the
trim. One builder for the closed loop's chain and for the controller's model of it
(ActuatorModel, which the wrench observer reads); with a rotor platform the model adds
the allocation and the motors (add_rotor_model)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer

from drake_aerial.model.rotors import WRENCH_SIZE
from drake_aerial.systems.actuators import Actuators, first_order_lag
from drake_aerial.systems.config import ActuatorConfig
from drake_aerial.systems.lag_compensator import lag_compensator
from drake_aerial.systems.rotors import RotorAllocation, make_allocator, motors


@dataclass
class ActuatorChain:
    """The systems of one chain in a builder: command -> [compensator] -> actuators."""
    compensator: object      # the lag compensator's LinearSystem, or None
    actuators: Actuators

    @property
    def command(self):
        """The input port the command goes to."""
        if self.compensator is not None:
            return self.compensator.get_input_port()
        return self.actuators.GetInputPort("command")

    @property
    def applied(self):
        """The output port of what the actuators apply."""
        return self.actuators.GetOutputPort("applied")


def add_actuator_chain(builder: DiagramBuilder, *, actuators: ActuatorConfig, size: int,
                       control_period: float, lead: float, pole: float,
                       trim: np.ndarray | None = None,
                       compensated=None) -> ActuatorChain:
    """Adds ``lag_compensator`` (when ``lead`` > 0: (1 + lead s) / (1 + pole s) per
    channel, or on the ``compensated`` channels, a boolean mask) and ``actuators`` to
    ``builder``, connected; their states default to ``trim`` when given. The caller
    connects ``command`` and ``applied``."""
    compensator = None
    if lead > 0:
        compensator = builder.AddNamedSystem("lag_compensator", lag_compensator(
            lead=lead, pole=pole, size=size, trim=trim, channels=compensated))
    chain = builder.AddNamedSystem("actuators", Actuators(
        config=actuators, size=size, control_period=control_period, trim=trim))
    if compensator is not None:
        builder.Connect(compensator.get_output_port(), chain.GetInputPort("command"))
    return ActuatorChain(compensator=compensator, actuators=chain)


class ActuatorModel(Diagram):
    """The controller's model of the actuator chain: the lag compensator (when the
    scenario has one), the delay and the lag, with the scenario's nominal values, started
    at the trim. command -> applied.

    .. pydrake_system::

        name: ActuatorModel
        input_ports:
        - command
        output_ports:
        - applied

    With a ``platform`` the model is the rotor path's (docs/design.md, "The rotor
    platform"): the compensator on tau_r only, the delay, then (F0, tau0) through the
    platform's allocation (its thrust bounds and saturation) and the motors' lag per
    rotor, and ``applied`` = (B f, the lagged tau_r), f the modelled thrusts: the base
    wrench the rotors make, not the one the laws asked for. ``parameters`` (the
    controller's model) gives the allocation's z1 and z1_perp.
    """

    def __init__(self, *, actuators: ActuatorConfig, size: int, control_period: float,
                 lead: float, pole: float, trim: np.ndarray, platform=None,
                 parameters=None):
        super().__init__()
        builder = DiagramBuilder()
        if platform is None:
            chain = add_actuator_chain(builder, actuators=actuators, size=size,
                                       control_period=control_period, lead=lead, pole=pole,
                                       trim=trim)
            builder.ExportInput(chain.command, "command")
            builder.ExportOutput(chain.applied, "applied")
        else:
            add_rotor_model(builder, actuators=actuators, size=size,
                            control_period=control_period, lead=lead, pole=pole,
                            trim=np.asarray(trim, dtype=float), platform=platform,
                            parameters=parameters)
        builder.BuildInto(self)
        self.set_name("actuator_model")


def add_rotor_model(builder: DiagramBuilder, *, actuators: ActuatorConfig, size: int,
                    control_period: float, lead: float, pole: float, trim: np.ndarray,
                    platform, parameters) -> None:
    """The rotor path of the closed loop (simulation.diagram's add_actuation with a
    platform), as the controller's model of it, exported as command -> applied: the
    actuators keep their delay and lose their lag, the compensator acts on tau_r only;
    rotor_allocation samples (F0, tau0) before the delay and holds the delayed thrusts
    (RotorAllocation's sampled form) or, without a delay, allocates the chain's output;
    the motors (a first-order lag per rotor) start at the trim's hover thrusts, the
    joint lag at its tau_r."""
    wrench_size = WRENCH_SIZE
    chain = add_actuator_chain(
        builder, actuators=actuators.without_lag(), size=size,
        control_period=control_period, lead=lead, pole=pole, trim=trim,
        compensated=np.arange(size) >= wrench_size)
    builder.ExportInput(chain.command, "command")
    allocator = make_allocator(platform, parameters)
    delay = chain.actuators.delay
    steps = chain.actuators.delay_steps if delay is not None and control_period > 0 else 0
    allocation = builder.AddNamedSystem("rotor_allocation", RotorAllocation(
        allocator, period=control_period, delay_steps=steps, start=trim[:wrench_size]))
    split = builder.AddNamedSystem("command_split", Demultiplexer([wrench_size, parameters.n]))
    builder.Connect(chain.applied, split.get_input_port())
    if steps:  # the allocation samples what the delay line samples
        sampled = builder.AddNamedSystem("command_sample",
                                         Demultiplexer([wrench_size, parameters.n]))
        if chain.compensator is not None:
            builder.Connect(chain.compensator.get_output_port(), sampled.get_input_port())
        else:
            builder.ConnectInput("command", sampled.get_input_port())
        builder.Connect(sampled.get_output_port(0), allocation.get_input_port())
    else:
        builder.Connect(split.get_output_port(0), allocation.get_input_port())
    thrusts = allocation.GetOutputPort("thrusts")
    if not platform.instantaneous_motors:
        rotor_lag = builder.AddNamedSystem("motors", motors(
            platform.time_constants(), start=allocator.allocate(trim[:wrench_size]).thrusts))
        builder.Connect(thrusts, rotor_lag.get_input_port())
        thrusts = rotor_lag.get_output_port()
    joints = split.get_output_port(1)
    if actuators.has_lag:
        joint_lag = builder.AddNamedSystem("joint_lag", first_order_lag(
            time_constant=actuators.lag_time_constant, size=parameters.n))
        joint_lag.configure_default_state(trim[wrench_size:])
        builder.Connect(joints, joint_lag.get_input_port())
        joints = joint_lag.get_output_port()
    wrench = builder.AddNamedSystem("rotor_wrench", MatrixGain(allocator.B))
    applied = builder.AddNamedSystem("applied_input", Multiplexer([wrench_size, parameters.n]))
    builder.Connect(thrusts, wrench.get_input_port())
    builder.Connect(wrench.get_output_port(), applied.get_input_port(0))
    builder.Connect(joints, applied.get_input_port(1))
    builder.ExportOutput(applied.get_output_port(), "applied")
