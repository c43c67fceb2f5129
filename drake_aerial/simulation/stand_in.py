"""A stand-in for a run's time series before the run: the series of a closed loop held at
its initial state over the scenario's duration, with the keys and shapes the run's own
will have (the same loggers through the same `time_series`). `simulate` hands it to the
worker that will draw the figures, which draws them on it while the simulation goes on
(`figures.rehearse`): the figures' text is then laid out when the real series arrives.
Not a result: nothing of it is written.
"""

from __future__ import annotations

import numpy as np

from drake_aerial.simulation.outputs import time_series
from drake_aerial.simulation.run import SimulationResult

#: Samples of the stand-in: the first and last times give the run's time axis.
SAMPLES = 3
#: Loggers of the full state (held at the initial one; the others log zeros).
STATE_LOGGERS = ("plant_state", "state_estimate")
#: Loggers whose first 9 values are a rotation matrix (the identity).
ROTATION_LOGGERS = ("R_WE_desired",)


def stand_in_series(closed_loop) -> dict:
    """The time series of ``closed_loop`` (from build_diagram) held at its initial state
    over [0, duration]: SAMPLES samples of every key the run's series will have."""
    duration = closed_loop.scenario.duration
    times = np.linspace(0.0, duration, SAMPLES)
    state = np.concatenate([np.asarray(x, float) for x in closed_loop.initial_state])
    logs = {}
    for name, logger in closed_loop.loggers.items():
        data = np.zeros((SAMPLES, logger.get_input_port().size()))
        if name in STATE_LOGGERS and data.shape[1] == state.size:
            data[:] = state
        elif name in ROTATION_LOGGERS:
            data[:, :9] = np.eye(3).ravel()
        logs[name] = (times, data)
    result = SimulationResult(closed_loop=closed_loop, logs=logs, jumps=(), diverged=False,
                              sim_time=duration, wall_time=None, simulator=None)
    with np.errstate(all="ignore"):  # zeros where a variance or a norm divides
        return time_series(result)
