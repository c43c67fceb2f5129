"""Actuators: G(s) = e^{-T s} / (1 + tau s) on every commanded channel, a discrete shift
register for the delay and a first-order lag, whose default state is the trim input: a
default context starts with nothing to drop at t = 0.

A delay of one control period (the shipped 1.5 ms) is Drake's C++ LinearSystem; a longer
one is a ShiftRegister, whose tick moves the N held samples along (O(N) memory and work;
one LinearSystem of N periods would hold dense (N size)^2 matrices)."""


import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LinearSystem, PassThrough

from drake_aerial.systems.config import ActuatorConfig


def delay_steps(delay: float, period: float) -> int:
    """N >= 1 with N h + h/2 nearest to ``delay``."""
    return max(1, int(round(delay / period - 0.5)))


def delay_line(*, steps: int, size: int, period: float, trim=None):
    """x[k+1] = (u, x_1..x_{N-1}),  y = x_N: the input N periods ago (the output equals
    Drake's DiscreteTimeDelay(period, N - 1, size), whose buffer holds one sample more than
    its count), every sample starting at ``trim`` (default zero). One period: a
    LinearSystem (its default state set by configure_default_state); more: a
    ShiftRegister."""
    if steps == 1:
        system = one_period_delay(size=size, period=period)
        if trim is not None:
            system.configure_default_state(np.asarray(trim, dtype=float))
        return system
    return ShiftRegister(steps=steps, size=size, period=period, trim=trim)


def one_period_delay(*, size: int, period: float) -> LinearSystem:
    """x[k+1] = u,  y = x: the input one period ago."""
    return LinearSystem(A=np.zeros((size, size)), B=np.eye(size), C=np.eye(size),
                        D=np.zeros((size, size)), time_period=period)


class ShiftRegister(LeafSystem):
    """The input N >= 2 periods ago: N samples of ``size`` held, moved along each period.

    .. pydrake_system::

        name: ShiftRegister
        input_ports:
        - u0
        output_ports:
        - y0

    Two state groups: x_1..x_{N-1} (newest first) and x_N, the output (a state output
    port: read without a Python call).
    """

    def __init__(self, *, steps: int, size: int, period: float, trim=None):
        super().__init__()
        if steps < 2:
            raise ValueError(f"a ShiftRegister holds N >= 2 periods, got {steps}")
        start = np.zeros(size) if trim is None else np.asarray(trim, dtype=float)
        self.steps, self.size = steps, size
        self._input = self.DeclareVectorInputPort("u0", size)
        self._held = self.DeclareDiscreteState(np.tile(start, steps - 1))
        self._last = self.DeclareDiscreteState(start)
        self.DeclareStateOutputPort("y0", self._last)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._shift)

    def _shift(self, context, discrete_state):
        held = context.get_discrete_state(self._held).get_value()
        size = self.size
        discrete_state.get_mutable_vector(self._last).SetFromVector(held[-size:])
        new = discrete_state.get_mutable_vector(self._held).get_mutable_value()
        new[size:] = held[:-size]
        new[:size] = self._input.Eval(context)

    def set_samples(self, context, value) -> None:
        """Every held sample of ``context`` (this system's) to ``value``."""
        value = np.asarray(value, dtype=float)
        context.SetDiscreteState(self._held, np.tile(value, self.steps - 1))
        context.SetDiscreteState(self._last, value)


def first_order_lag(*, time_constant: float, size: int) -> LinearSystem:
    """x_dot = (u - x) / tau,  y = x (FirstOrderLowPassFilter's dynamics)."""
    eye = np.eye(size)
    return LinearSystem(A=-eye / time_constant, B=eye / time_constant, C=eye,
                        D=np.zeros((size, size)))


class Actuators(Diagram):
    """command -> (delay) -> (lag) -> applied.

    .. pydrake_system::

        name: Actuators
        input_ports:
        - command
        output_ports:
        - applied

    With ``trim`` given, every actuator state defaults to it (at rest at the trim).
    """

    def __init__(self, *, config: ActuatorConfig, size: int, control_period: float,
                 trim: np.ndarray | None = None):
        super().__init__()
        config.validate()
        builder = DiagramBuilder()
        self.delay = self.lag = None
        chain = []
        if config.has_delay:
            self.delay_steps = delay_steps(config.delay, control_period)
            self.delay = builder.AddNamedSystem("delay", delay_line(
                steps=self.delay_steps, size=size, period=control_period, trim=trim))
            chain.append(self.delay)
        if config.has_lag:
            self.lag = builder.AddNamedSystem("lag", first_order_lag(
                time_constant=config.lag_time_constant, size=size))
            chain.append(self.lag)
        if not chain:
            chain.append(builder.AddNamedSystem("pass_through", PassThrough(size)))
        for upstream, downstream in zip(chain, chain[1:]):
            builder.Connect(upstream.get_output_port(), downstream.get_input_port())
        builder.ExportInput(chain[0].get_input_port(), "command")
        builder.ExportOutput(chain[-1].get_output_port(), "applied")
        builder.BuildInto(self)
        self.set_name("actuators")
        if trim is not None and self.lag is not None:
            self.lag.configure_default_state(np.asarray(trim, dtype=float))

    def SetTrim(self, root_context, trim: np.ndarray) -> None:
        """Sets every actuator state of ``root_context`` to ``trim``."""
        trim = np.asarray(trim, dtype=float)
        if self.delay is not None:
            context = self.delay.GetMyMutableContextFromRoot(root_context)
            if isinstance(self.delay, ShiftRegister):
                self.delay.set_samples(context, trim)
            else:
                context.SetDiscreteState(trim)
        if self.lag is not None:
            self.lag.GetMyMutableContextFromRoot(root_context).SetContinuousState(trim)
