"""When a run has diverged: the state judged against the reference it tracks.

A run is diverged when an entry of the plant state x = (q, v) is not finite, when the base
origin is farther than DIVERGENCE_POSITION_BOUND from the reference position (per axis),
or when a velocity or a joint angle is beyond DIVERGENCE_STATE_BOUND. The position is
judged relative to the reference, not to the world origin: a long run along a trajectory
that travels far (a descending screw passes 1 km after about 1,000 s) is not diverged while
it tracks it.

The paper's closed loop checks this at every control tick, in its shape controller (which
has the reference at hand and stops the simulation with ``EventStatus.ReachedTermination``,
message "diverged"); the quadrotor baseline checks it after every step, in a simulator
monitor. Both take their bounds from here.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import EventStatus

from drake_aerial.simulation.divergence_kernel import state_within_bounds

#: The largest distance (m, per world axis) between the base origin and the reference
#: position (the COM reference p_d of the paper's law; the end-effector reference of the
#: quadrotor baseline: both within an arm's length of the base when tracking).
DIVERGENCE_POSITION_BOUND = 1e3
#: The largest magnitude of every other state entry: velocities (m/s, rad/s) and joint
#: angles (rad); the base quaternion's entries are at most 1.
DIVERGENCE_STATE_BOUND = 1e3

DESCRIPTION = (f"a state entry went non-finite, the base went more than "
               f"{DIVERGENCE_POSITION_BOUND:g} m from its reference, or a velocity or joint "
               f"angle went beyond {DIVERGENCE_STATE_BOUND:g}")


def within_bounds(x: np.ndarray, p_reference: np.ndarray) -> bool:
    """Whether the plant state ``x`` is not diverged from the reference position
    ``p_reference`` (3): every entry within its bound, as one compiled call (a NaN fails
    it; no square is taken, which would overflow, and warn, on a huge entry). Both are
    float arrays (the ports' values: a controller checks it at every tick)."""
    return state_within_bounds(x, p_reference, DIVERGENCE_POSITION_BOUND,
                               DIVERGENCE_STATE_BOUND)


class DivergenceMonitor:
    """A simulator monitor (for closed loops whose controller does not stop a diverged
    run itself: the quadrotor baseline's): after every step, stops the run when the plant
    state (``state_port``) is not ``within_bounds`` of the reference position (the first
    three entries of ``reference_port``); ``diverged`` tells whether it did. The reference
    (an output that depends on time only) is evaluated at every step."""

    def __init__(self, diagram, context, *, state_port, reference_port):
        self._diagram = diagram
        self._state = state_port
        self._reference = reference_port
        self._system_contexts = (state_port.get_system().GetMyContextFromRoot(context),
                                 reference_port.get_system().GetMyContextFromRoot(context))
        self._succeeded = EventStatus.Succeeded()
        self.diverged = False

    def __call__(self, root_context):
        state_context, reference_context = self._system_contexts
        x = self._state.Eval(state_context)
        if within_bounds(x, self._reference.Eval(reference_context)[:3]):
            return self._succeeded
        self.diverged = True
        return EventStatus.ReachedTermination(self._diagram, "diverged")


class DivergenceCheck:
    """``diverged`` of a run whose shape controller stops it itself: whether the plant
    state of ``context`` (the simulator's) is now not ``within_bounds`` of the shape
    controller's reference position, read when asked (no Python call per step)."""

    def __init__(self, context, *, state_port, reference_port):
        self._context = context
        self._state = state_port
        self._reference = reference_port

    @property
    def diverged(self) -> bool:
        x = self._state.Eval(self._state.get_system().GetMyContextFromRoot(self._context))
        reference = self._reference.Eval(
            self._reference.get_system().GetMyContextFromRoot(self._context))
        return not within_bounds(x, reference[:3])


__all__ = ["DESCRIPTION", "DIVERGENCE_POSITION_BOUND", "DIVERGENCE_STATE_BOUND",
           "DivergenceCheck", "DivergenceMonitor", "within_bounds"]
