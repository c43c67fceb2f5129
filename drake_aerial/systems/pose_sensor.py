"""PoseSensor: motion capture of the base pose at its rate, noisy on SE(3), released
latency_periods whole periods late, with dropouts (``sensing.config.PoseSensorConfig``)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aerial.model.plant import StateLayout
from drake_aerial.sensing.config import PoseSensorConfig
from drake_aerial.sensing.layouts import POSE_MEASUREMENT
from drake_aerial.sensing.sensor_models import NO_POSE, PoseModel


class PoseSensor(LeafSystem):
    """Samples the base pose of ``plant_state`` every 1 / rate_hz s (from t = 0) and
    releases sample j at the tick latency_periods periods after it.

    .. pydrake_system::

        name: PoseSensor
        input_ports:
        - plant_state
        output_ports:
        - pose_measurement

    ``plant_state`` is the plant's (q, v) (``model.plant.StateLayout``); the measured pose
    is the base frame B's. ``pose_measurement`` is a POSE_MEASUREMENT (``sensing.layouts``)
    held from its release to the next: over [t_j, t_{j+1}) the sample taken at
    t_{j - latency_periods}, with its capture time; before the first release it is not
    valid (capture time -inf). The samples waiting for release are a shift register in
    the discrete state; the output is a state output. Sample j's noise is a function of
    (seed, name, j) only (``sensing.noise``)."""

    def __init__(self, *, n: int, config: PoseSensorConfig, seed: int,
                 name: str = "pose_sensor"):
        super().__init__()
        self.model = PoseModel(config=config, seed=seed, name=name)
        self._layout = StateLayout(n)
        self._latency = config.latency_periods
        self._state = self.DeclareVectorInputPort("plant_state", self._layout.size)
        self._released = self.DeclareDiscreteState(NO_POSE)
        self._count = self.DeclareDiscreteState(1)
        # Sample j - 1 first, sample j - L last (none with L = 0).
        self._waiting = (self.DeclareDiscreteState(np.tile(NO_POSE, self._latency))
                         if self._latency else None)
        self.DeclareStateOutputPort("pose_measurement", self._released)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, 0.0, self._tick)

    def _tick(self, context, discrete_state):
        j = int(context.get_discrete_state(self._count).get_value()[0])
        x = self._state.Eval(context)
        q = self._layout.q(x)
        sample = self.model.measure(j, self._layout.positions.block(q, "p_WB"),
                                    self._layout.rotation(q), context.get_time())
        discrete_state.get_mutable_vector(self._count).SetFromVector([j + 1])
        if self._waiting is None:
            discrete_state.get_mutable_vector(self._released).SetFromVector(sample)
            return
        size = POSE_MEASUREMENT.size
        waiting = context.get_discrete_state(self._waiting).get_value()
        discrete_state.get_mutable_vector(self._released).SetFromVector(waiting[-size:])
        shifted = discrete_state.get_mutable_vector(self._waiting).get_mutable_value()
        shifted[size:] = waiting[:-size]
        shifted[:size] = sample


__all__ = ["PoseSensor"]
