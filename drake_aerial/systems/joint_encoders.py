"""JointEncoders: the joint angles quantized to the encoders' resolution, sampled at the
control rate (``sensing.config.JointEncoderConfig``)."""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aerial.model.plant import StateLayout
from drake_aerial.sensing.config import JointEncoderConfig
from drake_aerial.sensing.layouts import encoder_sample_layout
from drake_aerial.sensing.sensor_models import quantize


class JointEncoders(LeafSystem):
    """Samples the joints of ``plant_state`` every ``period`` s (from t = 0), each angle
    rounded to the nearest multiple of 2 pi / 2^bits, and holds the sample.

    .. pydrake_system::

        name: JointEncoders
        input_ports:
        - plant_state
        output_ports:
        - encoder_sample

    ``encoder_sample`` is an encoder_sample_layout(n) (``sensing.layouts``): the quantized
    angles of the sample taken at t_k, and t_k (-inf before the first sample); a state
    output."""

    def __init__(self, *, n: int, config: JointEncoderConfig, period: float):
        super().__init__()
        config.validate()
        if not (period > 0 and math.isfinite(period)):
            raise ValueError(f"period={period!r} must be positive and finite")
        self.resolution = config.resolution
        self._layout = StateLayout(n)
        self._sample_layout = encoder_sample_layout(n)
        self._state = self.DeclareVectorInputPort("plant_state", self._layout.size)
        self._sample = self.DeclareDiscreteState(
            self._sample_layout.pack(r=np.zeros(n), sample_time=-math.inf))
        self._r = self._layout.positions.slice("r")   # (q leads the state)
        self._sample_r = self._sample_layout.slice("r")
        self._sample_time = self._sample_layout.offset("sample_time")
        self.DeclareStateOutputPort("encoder_sample", self._sample)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._tick)

    def _tick(self, context, discrete_state):
        sample = np.empty(self._sample_layout.size)
        sample[self._sample_r] = quantize(self._state.Eval(context)[self._r], self.resolution)
        sample[self._sample_time] = context.get_time()
        discrete_state.get_mutable_vector(self._sample).SetFromVector(sample)


__all__ = ["JointEncoders"]
