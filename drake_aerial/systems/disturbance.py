"""DisturbanceSource: uniform random forces and torques on Drake's RandomSource."""


from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import AffineSystem, RandomSource


@dataclass
class DisturbanceConfig:
    enabled: bool = True
    # Bound |d_i| <= amplitude_i of (force on the base incl. the unactuated direction (N),
    # torque on the base (N m), joint torques (N m)), base frame; one entry per channel.
    amplitude: list[float] = field(
        default_factory=lambda: [2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 0.1, 0.1])
    # Each sample is held this long (s).
    sample_interval: float = 0.01

    def validate(self, n: int) -> "DisturbanceConfig":
        amplitude = np.asarray(self.amplitude, dtype=float)
        if amplitude.shape != (6 + n,) or np.any(amplitude < 0):
            raise ValueError(f"disturbance.amplitude needs 6 + n = {6 + n} non-negative "
                             f"entries, got {self.amplitude!r}")
        if not self.sample_interval > 0:
            raise ValueError(f"disturbance.sample_interval={self.sample_interval!r} "
                             "must be positive")
        return self


class DisturbanceSource(Diagram):
    """d = amplitude * (2 U - 1), U ~ uniform[0, 1) from a RandomSource, held for
    ``sample_interval``. Seed it with ``diagram.SetRandomContext(context,
    RandomGenerator(seed))``.

    .. pydrake_system::

        name: DisturbanceSource
        output_ports:
        - disturbance
    """

    def __init__(self, *, config: DisturbanceConfig, n: int):
        super().__init__()
        config.validate(n)
        size = 6 + n
        amplitude = np.asarray(config.amplitude, dtype=float)
        builder = DiagramBuilder()
        uniform = builder.AddNamedSystem("uniform", RandomSource(
            RandomDistribution.kUniform, size, config.sample_interval))
        scale = builder.AddNamedSystem("scale", AffineSystem(
            A=np.zeros((0, 0)), B=np.zeros((0, size)), f0=np.zeros(0),
            C=np.zeros((size, 0)), D=np.diag(2.0 * amplitude), y0=-amplitude))
        builder.Connect(uniform.get_output_port(), scale.get_input_port())
        builder.ExportOutput(scale.get_output_port(), "disturbance")
        builder.BuildInto(self)
        self.set_name("disturbance")
