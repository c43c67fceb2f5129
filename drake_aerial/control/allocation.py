"""Control allocation: the rotor thrusts f that make a base wrench w = (<F0, z1>,
<F0, z1_perp>, tau0) = B f within the thrust bounds f_min <= f <= f_max (pure math;
docs/design.md, "The rotor platform").

Inside the envelope (w = B f for some admissible f) the result is exact: the
minimum-norm solution B^+ w moved along the null space of B to the admissible point
nearest to it (the admissible thrusts of least norm). N = 5: no null space. N = 6: one
direction, and the admissible interval of its coefficient is the intersection of one
interval per rotor (closed form). N >= 7: the nearest point of the admissible polytope
of null-space coefficients (control.projection, a finite active-set method).

Outside the envelope the priority is tau0 first:

1. keep tau0 and move the force part along the segment from the demanded force toward
   the centre force F_c (the force of every rotor at mid-bounds, (f_min + f_max) / 2),
   as little as admissible;
2. when tau0 cannot be made even with F_c, move the whole wrench along the segment
   toward the centre wrench w_c = B (f_min + f_max) / 2, as little as admissible.

Each is the largest s in [0, 1] with anchor + s (w - anchor) admissible: in closed form
for N <= 6 (every rotor's bound is linear in s and in the null-space coefficient), by
bisection to 1e-12 for N >= 7.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_aerial.control.projection import nearest_to_origin

#: The status of an allocation.
EXACT, TORQUE_KEPT, SCALED = 0, 1, 2
#: The wrench rows of the force part and of tau0.
FORCE, TORQUE = slice(0, 2), slice(2, 5)


@dataclass
class AllocationResult:
    thrusts: np.ndarray   # f (N), within the bounds
    status: int           # EXACT, TORQUE_KEPT or SCALED
    scale: float          # s: 1 when EXACT


class Allocator:
    """The allocation of one platform: B (5 x N, N >= 5, of full rank 5) and the
    bounds."""

    def __init__(self, B, f_min, f_max):
        B = np.asarray(B, dtype=float)
        self.B, self.f_min, self.f_max = B, np.asarray(f_min, float), np.asarray(f_max, float)
        count = B.shape[1]
        if B.shape[0] != 5 or count < 5:
            raise ValueError(f"the allocation takes a 5 x N map, N >= 5, got {B.shape}")
        _, singular, Vt = np.linalg.svd(B)
        self.condition = float(singular[0] / singular[-1])
        self.pinv = np.linalg.pinv(B)
        self.null = Vt[5:]            # (N - 5) x N, orthonormal rows
        self.center = 0.5 * (self.f_min + self.f_max)
        self.center_wrench = B @ self.center
        # Slack of the bound checks: the round-off of B^+ w and of the null-space step
        # (a few ulps of the largest bound per rotor), so that a thrust at its bound
        # stays admissible; clipping then moves f by at most this much.
        scale = float(np.max(np.abs(np.concatenate([self.f_min, self.f_max]))))
        self.slack = 8.0 * count * np.finfo(float).eps * max(scale, 1.0)
        self._precompute()

    def _precompute(self) -> None:
        """What every allocation of this map reuses (the allocation runs once per control
        tick): the slackened bounds and, for N = 6, the null vector's split into the
        rotors it moves (live) and those it does not (flat)."""
        self._lo, self._hi = self.f_min - self.slack, self.f_max + self.slack
        if self.null.shape[0] != 1:
            return
        n = self.null[0]
        self._flat = np.abs(n) <= 1e-12 * np.max(np.abs(n))
        self._any_flat = bool(self._flat.any())
        self._live = ~self._flat
        self._n_live = n[self._live]
        self._lo_live, self._hi_live = self._lo[self._live], self._hi[self._live]

    # ----- the closed form ---------------------------------------------------------
    def _rows(self, g, h):
        """Rows (a, b) of the conditions a s <= b on s, for f0(s) = g + s h, that the
        null-space interval be nonempty (all bounds linear in s and in c)."""
        lo, hi = self._lo, self._hi
        if self.null.shape[0] == 0:
            # f = g + s h within [lo, hi].
            return np.concatenate([h, -h]), np.concatenate([hi - g, g - lo])
        flat, live = self._flat, self._live
        rows_a, rows_b = [h[flat], -h[flat]], [hi[flat] - g[flat], g[flat] - lo[flat]]
        n = self._n_live
        # c >= (L - g - s h) / n and c <= (U - g - s h) / n for n > 0 (swapped for n < 0):
        # each bound alpha + beta s.
        first = (self._lo_live - g[live]) / n, -h[live] / n
        second = (self._hi_live - g[live]) / n, -h[live] / n
        positive = n > 0
        lower = (np.where(positive, first[0], second[0]), first[1])
        upper = (np.where(positive, second[0], first[0]), first[1])
        # lower_j(s) <= upper_k(s) for every pair: (beta_j - beta_k) s <= alpha_k - alpha_j.
        rows_a.append((lower[1][:, None] - upper[1][None, :]).ravel())
        rows_b.append((upper[0][None, :] - lower[0][:, None]).ravel())
        return np.concatenate(rows_a), np.concatenate(rows_b)

    def interval(self, f0) -> tuple[float, float] | None:
        """The admissible interval [c_lo, c_hi] of the null-space coefficient of
        f0 + c n (N = 6), or None when it is empty. N = 5: (0, 0) when f0 is
        admissible."""
        lo, hi = self._lo, self._hi
        if self.null.shape[0] == 0:
            return (0.0, 0.0) if ((lo <= f0) & (f0 <= hi)).all() else None
        if self._any_flat:
            flat = self._flat
            if ((f0[flat] < lo[flat]) | (f0[flat] > hi[flat])).any():
                return None
            f0 = f0[self._live]
        n = self._n_live
        a, b = (self._lo_live - f0) / n, (self._hi_live - f0) / n
        c_lo, c_hi = float(np.minimum(a, b).max()), float(np.maximum(a, b).min())
        return (c_lo, c_hi) if c_lo <= c_hi else None

    def exact(self, w) -> np.ndarray | None:
        """The admissible f with B f = w nearest to B^+ w, or None outside the
        envelope."""
        f0 = self.pinv @ np.asarray(w, dtype=float)
        if self.null.shape[0] > 1:
            return self._exact_polytope(f0)
        interval = self.interval(f0)
        if interval is None:
            return None
        if self.null.shape[0] == 0:
            return np.minimum(np.maximum(f0, self.f_min), self.f_max)
        c = min(max(0.0, interval[0]), interval[1])
        return np.minimum(np.maximum(f0 + c * self.null[0], self.f_min), self.f_max)

    def _exact_polytope(self, f0) -> np.ndarray | None:
        """N >= 7: f0 + N^T c with c the admissible coefficients nearest 0."""
        Nt = self.null.T
        c = nearest_to_origin(np.vstack([Nt, -Nt]),
                              np.concatenate([self.f_max - f0, f0 - self.f_min]),
                              self.slack)
        return None if c is None else np.clip(f0 + Nt @ c, self.f_min, self.f_max)

    def largest_scale(self, anchor, direction) -> float:
        """The largest s in [0, 1] with anchor + s direction inside the envelope (the
        anchor inside it)."""
        if self.null.shape[0] > 1:
            return self._bisected_scale(anchor, direction)
        a, b = self._rows(self.pinv @ anchor, self.pinv @ direction)
        growing = a > 0
        limits = b[growing] / a[growing]
        return float(min(1.0, max(0.0, limits.min()))) if limits.size else 1.0

    def _bisected_scale(self, anchor, direction) -> float:
        """N >= 7: the largest admissible s, by bisection (the admissible s are an
        interval containing 0: the envelope is convex)."""
        if self.exact(anchor + direction) is not None:
            return 1.0
        lo, hi = 0.0, 1.0
        while hi - lo > 1e-12:
            mid = 0.5 * (lo + hi)
            if self.exact(anchor + mid * direction) is not None:
                lo = mid
            else:
                hi = mid
        return lo

    def allocate(self, w) -> AllocationResult:
        """The thrusts for ``w`` with the priority of this module's docstring."""
        w = np.asarray(w, dtype=float)
        f = self.exact(w)
        if f is not None:
            return AllocationResult(f, EXACT, 1.0)
        anchor = np.concatenate([self.center_wrench[FORCE], w[TORQUE]])
        status = TORQUE_KEPT
        if self.exact(anchor) is None:
            anchor, status = self.center_wrench, SCALED
        s = self.largest_scale(anchor, w - anchor)
        f = self.exact(anchor + s * (w - anchor))
        if f is None:  # round-off at the envelope's edge: step back inside
            f = self.exact(anchor + (s * (1.0 - 1e-9)) * (w - anchor))
        return AllocationResult(f, status, s)


__all__ = ["Allocator", "AllocationResult", "EXACT", "TORQUE_KEPT", "SCALED"]
