"""The hybrid exponential-coordinate attitude error of eqs. (22)-(26).

xi_e lives in the ball |xi_e| <= pi + delta. Exponential coordinates with |xi| < 2 pi are
in one-to-one correspondence with unit quaternions other than -1, so xi_e is carried as a
*lifted* quaternion of R_e: its sign is the branch (w >= 0: principal, |xi| <= pi;
w < 0: extended, pi < |xi| < 2 pi). The sign is kept continuous by choosing, at every
evaluation, the sign nearest a stored reference quaternion (updated every control tick);
crossing |xi| = pi therefore changes nothing. The jump of (22),
xi+ = xi- - 2 pi xi- / |xi-|, is exactly the negation of the lifted quaternion.
"""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.math.so3 import exponential_coordinates, quaternion_wxyz

__all__ = ["lifted_quaternion", "exponential_coordinates", "is_extended", "jump_guard",
           "jump"]


def lifted_quaternion(R_e: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The unit quaternion of R_e with the sign nearest ``reference``."""
    q = quaternion_wxyz(np.asarray(R_e, dtype=float))
    return q if float(q @ reference) >= 0.0 else -q


def is_extended(q: np.ndarray) -> bool:
    """True on the extended branch (|xi| > pi)."""
    return bool(q[0] < 0.0)


def jump_guard(xi: np.ndarray, delta: float) -> float:
    """Witness of the jump set (26): |xi| - (pi + delta); it crosses zero upwards only
    while <omega_e, xi_e> > 0, i.e. moving outward."""
    return math.sqrt(float(xi @ xi)) - (math.pi + delta)


def jump(q: np.ndarray) -> np.ndarray:
    """The jump map of (22): xi+ = xi- - 2 pi xi-/|xi-|, i.e. q+ = -q-."""
    return -np.asarray(q)
