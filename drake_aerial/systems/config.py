"""The configurations of the blocks around the paper's law (the actuators, the
disturbance), as typed YAML dataclasses: the scenario reads them, the systems take them.

(No `from __future__ import annotations`: Drake's yaml_load_typed reads field types at run
time.)
"""


import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from drake_aerial.model.layouts import disturbance_layout
from drake_aerial.validation import BadInputError

#: The short form of the disturbance bounds: the base's six channels and one for every
#: joint (the length of d for one joint).
_SHORT_AMPLITUDES = disturbance_layout(1).size


@dataclass
class ActuatorConfig:
    # First-order lag time constant (s); 0: no lag (the limit is exact: the lag's block
    # is left out).
    lag_time_constant: float = 0.041
    # Pure delay (s); 0: none. The command is sampled and held at the control period h;
    # the delay is realised as N whole periods of a discrete shift register, N >= 1
    # chosen so that N h + h/2 (the hold's own average delay) is nearest to it.
    delay: float = 0.0015
    # Former spellings of 0 above, still read: false is lag_time_constant: 0 (delay: 0).
    lag_enabled: bool = True
    delay_enabled: bool = True

    @property
    def has_lag(self) -> bool:
        return self.lag_enabled and self.lag_time_constant != 0

    @property
    def has_delay(self) -> bool:
        return self.delay_enabled and self.delay != 0

    def read_former_spellings(self) -> "ActuatorConfig":
        """lag_enabled / delay_enabled: false become a lag / delay of 0 (in place)."""
        if not self.lag_enabled:
            self.lag_time_constant, self.lag_enabled = 0.0, True
        if not self.delay_enabled:
            self.delay, self.delay_enabled = 0.0, True
        return self

    def validate(self) -> "ActuatorConfig":
        """Checks the numbers (the former spellings of off read first)."""
        self.read_former_spellings()
        if not (0 <= self.lag_time_constant < math.inf):
            raise BadInputError(f"actuators.lag_time_constant={self.lag_time_constant!r} "
                                "must be finite and >= 0 (0: no lag)")
        if not (0 <= self.delay < math.inf):
            raise BadInputError(f"actuators.delay={self.delay!r} must be finite and >= 0 "
                                "(0: none)")
        return self

    def without_lag(self) -> "ActuatorConfig":
        """The same actuators without their lag (a rotor platform's base channels)."""
        return dataclasses.replace(self, lag_time_constant=0.0, lag_enabled=True)


@dataclass
class DisturbanceConfig:
    # The former spelling of the section's presence, still read: false is
    # disturbance: null (none).
    enabled: bool = True
    # Bound |d_i| <= amplitude_i of (force on the base incl. the unactuated direction (N),
    # torque on the base (N m), joint torques (N m)), base frame: one entry per channel
    # (model.layouts.disturbance_layout), or 7 entries, the last one for every joint.
    amplitude: list[float] = field(
        default_factory=lambda: [2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 0.1])
    # Each sample is held this long (s).
    sample_interval: float = 0.01

    def amplitudes(self, n: int) -> np.ndarray:
        """The bound of each channel of d."""
        amplitude = np.asarray(self.amplitude, dtype=float)
        layout = disturbance_layout(n)
        if amplitude.size == _SHORT_AMPLITUDES and n != 1:
            joints = layout.slice("tau_r").start
            amplitude = np.concatenate([amplitude[:joints], np.full(n, amplitude[joints])])
        return amplitude

    def validate(self, n: int) -> "DisturbanceConfig":
        amplitude = np.asarray(self.amplitude, dtype=float)
        size = disturbance_layout(n).size
        if amplitude.shape not in ((size,), (_SHORT_AMPLITUDES,)) \
                or np.any(~(amplitude >= 0)) or not np.all(np.isfinite(amplitude)):
            raise BadInputError(f"disturbance.amplitude={self.amplitude!r} needs 6 + n = "
                                f"{size} (or {_SHORT_AMPLITUDES}) finite non-negative entries")
        if not (0 < self.sample_interval < math.inf):
            raise BadInputError(f"disturbance.sample_interval={self.sample_interval!r} "
                                "must be positive and finite")
        return self


__all__ = ["ActuatorConfig", "DisturbanceConfig"]
