"""Whether a sampled shape law can reach the jump set (26) before its next tick, compiled
(numba): the test that decides, once per tick, whether the witness function of the jump
is evaluated in the steps up to the next tick (`systems.shape_controller`,
`systems.fused_controller`)."""

import math

from numba import njit

from drake_aerial.control.layouts import DIAGNOSTICS_OMEGA_E_NORM, DIAGNOSTICS_XI_E

#: The window about the jump set: within GUARD_WINDOW_TICKS * |omega_e| * h +
#: GUARD_WINDOW_MIN of pi + delta; |xi_e| cannot move faster than |omega_e|
#: (d|xi|/dt = <xi/|xi|, J_a(xi) omega_e> = <xi/|xi|, omega_e>).
GUARD_WINDOW_TICKS = 10.0
GUARD_WINDOW_MIN = 1e-2


@njit(cache=True, nogil=True)
def near_jump_set(diagnostics, delta, period):
    """From the shape law's diagnostics at the last tick (control.layouts'
    shape_diagnostics layout: xi_e, |omega_e|): False when |xi_e| is too far from
    pi + delta (the jump guard `hybrid.jump_guard`) to reach it within the window of a
    tick of ``period``; the guard of a sampled law is constant until the next tick."""
    squared = 0.0
    for e in range(3):
        squared += diagnostics[DIAGNOSTICS_XI_E + e] * diagnostics[DIAGNOSTICS_XI_E + e]
    last = math.sqrt(squared) - (math.pi + delta)
    window = (GUARD_WINDOW_TICKS * diagnostics[DIAGNOSTICS_OMEGA_E_NORM] * period
              + GUARD_WINDOW_MIN)
    return last >= -window
