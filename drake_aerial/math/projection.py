"""The point nearest the origin of a polytope {x : A x <= b} (pure math): Goldfarb and
Idnani's dual active-set method with the identity Hessian. It starts at x = 0, adds the
most violated constraint at each step while keeping the multipliers non-negative, and
ends after finitely many steps at the projection, or proves the polytope empty. The
result is recomputed from its active set (x = N (N^T N)^-1 b_A), so it is exact to
round-off in the directions the active constraints fix.

The allocation uses it for N >= 7 rotors (a null space of dimension 2 or more).
"""

from __future__ import annotations

import numpy as np


def nearest_to_origin(A, b, tolerance: float) -> np.ndarray | None:
    """argmin ||x|| subject to A x <= b + tolerance, or None when that set is empty.

    ``A`` is (m, k), ``b`` (m,)."""
    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    k = A.shape[1]
    x = np.zeros(k)
    active: list[int] = []
    multipliers = np.zeros(0)
    for _ in range(4 * A.shape[0] + 10):
        violation = A @ x - b
        p = int(np.argmax(violation))
        if violation[p] <= tolerance:
            return _from_active_set(A, b, active, x)
        a_p = A[p]
        u_p = 0.0
        while True:
            if active:
                N = A[active].T                              # k x |A|
                r = np.linalg.lstsq(N, a_p, rcond=None)[0]   # (N^T N)^-1 N^T a_p
                z = a_p - N @ r
            else:
                r, z = np.zeros(0), a_p.copy()
            zz = float(z @ z)
            full = (float(a_p @ x - b[p]) / zz) if zz > 1e-14 * float(a_p @ a_p) else np.inf
            blocking = np.flatnonzero(r > 1e-14)
            partial, drop = np.inf, -1
            if blocking.size:
                ratios = multipliers[blocking] / r[blocking]
                j = int(np.argmin(ratios))
                partial, drop = float(ratios[j]), int(blocking[j])
            if not np.isfinite(full) and not np.isfinite(partial):
                return None                                  # the polytope is empty
            t = min(full, partial)
            if np.isfinite(full):
                x = x - t * z
            multipliers = multipliers - t * r
            u_p += t
            if t == full:
                active.append(p)
                multipliers = np.append(multipliers, u_p)
                break
            del active[drop]
            multipliers = np.delete(multipliers, drop)
    raise RuntimeError("the active-set projection did not terminate")


def _from_active_set(A, b, active, x) -> np.ndarray:
    """The nearest point of the active constraints' affine set, or ``x`` (none)."""
    if not active:
        return np.zeros_like(x)
    N = A[active].T
    return N @ np.linalg.lstsq(N.T @ N, b[active], rcond=None)[0]


__all__ = ["nearest_to_origin"]
