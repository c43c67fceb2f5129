"""Actuators: G(s) = e^{-T s} / (1 + tau s) on every commanded channel, from Drake's
DiscreteTimeDelay and FirstOrderLowPassFilter, started at a trim input."""


from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import DiscreteTimeDelay, FirstOrderLowPassFilter, PassThrough


@dataclass
class ActuatorConfig:
    # First-order lag time constant (s) and whether the lag is simulated.
    lag_time_constant: float = 0.041
    lag_enabled: bool = True
    # Pure delay (s) and whether it is simulated. The command is sampled and held at the
    # control period h; the delay is realised as N whole periods of a DiscreteTimeDelay,
    # N chosen so that N h + h/2 (the hold's own average delay) is nearest to it.
    delay: float = 0.0015
    delay_enabled: bool = True

    def validate(self) -> "ActuatorConfig":
        if self.lag_enabled and not self.lag_time_constant > 0:
            raise ValueError(f"actuators.lag_time_constant={self.lag_time_constant!r} "
                             "must be positive")
        if self.delay_enabled and not self.delay > 0:
            raise ValueError(f"actuators.delay={self.delay!r} must be positive")
        return self


def delay_steps(delay: float, period: float) -> int:
    """N >= 1 with N h + h/2 nearest to ``delay``."""
    return max(1, int(round(delay / period - 0.5)))


class Actuators(Diagram):
    """command -> (delay) -> (lag) -> applied.

    .. pydrake_system::

        name: Actuators
        input_ports:
        - command
        output_ports:
        - applied
    """

    def __init__(self, *, config: ActuatorConfig, size: int, control_period: float):
        super().__init__()
        config.validate()
        builder = DiagramBuilder()
        self.delay = self.lag = None
        chain = []
        if config.delay_enabled:
            self.delay_steps = delay_steps(config.delay, control_period)
            self.delay = builder.AddNamedSystem("delay", DiscreteTimeDelay(
                control_period, self.delay_steps, size))
            chain.append(self.delay)
        if config.lag_enabled:
            self.lag = builder.AddNamedSystem(
                "lag", FirstOrderLowPassFilter(config.lag_time_constant, size))
            chain.append(self.lag)
        if not chain:
            chain.append(builder.AddNamedSystem("pass_through", PassThrough(size)))
        for upstream, downstream in zip(chain, chain[1:]):
            builder.Connect(upstream.get_output_port(), downstream.get_input_port())
        builder.ExportInput(chain[0].get_input_port(), "command")
        builder.ExportOutput(chain[-1].get_output_port(), "applied")
        builder.BuildInto(self)
        self.set_name("actuators")

    def SetTrim(self, root_context, trim: np.ndarray) -> None:
        """Starts every actuator state at ``trim`` (so nothing drops at t = 0)."""
        trim = np.asarray(trim, dtype=float)
        if self.delay is not None:
            context = self.delay.GetMyMutableContextFromRoot(root_context)
            size = context.get_discrete_state_vector().size()
            context.SetDiscreteState(np.tile(trim, size // trim.size))
        if self.lag is not None:
            self.lag.set_initial_output_value(
                self.lag.GetMyMutableContextFromRoot(root_context), trim)
