"""Control allocation: the rotor thrusts f that make a base wrench w = (<F0, z1>,
<F0, z1_perp>, tau0) = B f within the thrust bounds f_min <= f <= f_max (pure math;
docs/design.md, "The rotor platform").

Inside the envelope (w = B f for some admissible f) the result is exact: the
minimum-norm solution B^+ w moved along the null space of B to the admissible point
nearest to it (the admissible thrusts of least norm). N = 5: no null space. N = 6: one
direction, and the admissible interval of its coefficient is the intersection of one
interval per rotor (closed form). N >= 7: the nearest point of the admissible polytope
of null-space coefficients (math.projection, a finite active-set method).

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

import math
from dataclasses import dataclass

import numpy as np

from drake_aerial.math.layout import Layout
from drake_aerial.math.projection import nearest_to_origin

#: The status of an allocation.
EXACT, TORQUE_KEPT, SCALED = 0, 1, 2
#: An allocation's status as a packed vector (RotorAllocation's ``status`` port): the
#: status code and the scale s.
STATUS_LAYOUT = Layout.of(("status", ()), ("scale", ()))
#: The wrench rows of the force part and of tau0.
FORCE, TORQUE = slice(0, 2), slice(2, 5)


@dataclass
class AllocationResult:
    thrusts: np.ndarray   # f (N), within the bounds
    status: int           # EXACT, TORQUE_KEPT or SCALED
    scale: float          # s: 1 when EXACT

    def status_vector(self) -> np.ndarray:
        """(status, scale) packed as STATUS_LAYOUT."""
        return STATUS_LAYOUT.pack(status=float(self.status), scale=float(self.scale))


class Allocator:
    """The allocation of one platform: B (5 x N, N >= 5, of full rank 5) and the
    bounds, read when it is built (what every allocation reuses is computed then: build
    a new Allocator for other bounds)."""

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
        rotors it moves (live) and those it does not (flat), as Python floats."""
        self._lo, self._hi = self.f_min - self.slack, self.f_max + self.slack
        if self.null.shape[0] != 1:
            return
        n = self.null[0]
        flat = np.abs(n) <= 1e-12 * np.max(np.abs(n))
        # (index, lower, upper[, null-vector entry]) of the flat and the live rotors.
        lo, hi = self._lo.tolist(), self._hi.tolist()
        self._flat_floats = [(i, lo[i], hi[i]) for i in np.flatnonzero(flat).tolist()]
        self._live_floats = [(i, lo[i], hi[i], float(n[i]))
                             for i in np.flatnonzero(~flat).tolist()]

    def interval(self, f0) -> tuple[float, float] | None:
        """The admissible interval [c_lo, c_hi] of the null-space coefficient of
        f0 + c n (N = 6), or None when it is empty. N = 5: (0, 0) when f0 is
        admissible."""
        lo, hi = self._lo, self._hi
        if self.null.shape[0] == 0:
            return (0.0, 0.0) if ((lo <= f0) & (f0 <= hi)).all() else None
        return self._interval_of_floats(f0.tolist())

    def _interval_of_floats(self, f0) -> tuple[float, float] | None:
        """``interval`` for N = 6 on a list of floats: the flat rotors' bounds checked, the
        live ones' intervals intersected, in Python floats (the same IEEE operations as
        numpy's, without its per-call cost on six entries)."""
        for i, lo, hi in self._flat_floats:
            if f0[i] < lo or f0[i] > hi:
                return None
        c_lo, c_hi = -math.inf, math.inf
        for i, lo, hi, n in self._live_floats:
            f = f0[i]
            a, b = (lo - f) / n, (hi - f) / n
            if n < 0.0:
                a, b = b, a
            if a > c_lo:
                c_lo = a
            if b < c_hi:
                c_hi = b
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

    def _inside(self, w) -> bool:
        """Whether w is inside the envelope (``exact(w) is not None``, without its
        thrusts for N <= 6)."""
        if self.null.shape[0] > 1:
            return self.exact(w) is not None
        return self.interval(self.pinv @ w) is not None

    def largest_scale(self, anchor, direction) -> float:
        """The largest s in [0, 1] with anchor + s direction inside the envelope (the
        anchor inside it)."""
        if self.null.shape[0] > 1:
            return self._bisected_scale(anchor, direction)
        g, h = self.pinv @ anchor, self.pinv @ direction
        if self.null.shape[0] == 1:
            limit = self._scale_limit_of_floats(g.tolist(), h.tolist())
            return 1.0 if limit is None else float(min(1.0, max(0.0, limit)))
        # N = 5: f = g + s h within [lo, hi], the rows a s <= b.
        a = np.concatenate([h, -h])
        b = np.concatenate([self._hi - g, g - self._lo])
        growing = a > 0
        limits = b[growing] / a[growing]
        return float(min(1.0, max(0.0, limits.min()))) if limits.size else 1.0

    def _scale_limit_of_floats(self, g, h) -> float | None:
        """N = 6: the smallest b / a over the rows a s <= b on s that keep the null-space
        interval of g + s h nonempty (every bound linear in s and in the coefficient),
        with a > 0 (None when there is none), in Python floats."""
        rows = []
        for i, lo, hi in self._flat_floats:
            rows += [(h[i], hi - g[i]), (-h[i], g[i] - lo)]
        # Each live rotor's interval of c is [lower_j(s), upper_j(s)], both alpha + beta s
        # with the same beta = -h / n; every lower_j <= upper_k.
        lowers, uppers = [], []
        for i, lo, hi, n in self._live_floats:
            first, second, beta = (lo - g[i]) / n, (hi - g[i]) / n, -h[i] / n
            lowers.append((first if n > 0 else second, beta))
            uppers.append((second if n > 0 else first, beta))
        rows += [(beta_j - beta_k, alpha_k - alpha_j)
                 for alpha_j, beta_j in lowers for alpha_k, beta_k in uppers]
        limits = [b / a for a, b in rows if a > 0]
        return min(limits) if limits else None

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
        if not self._inside(anchor):
            anchor, status = self.center_wrench, SCALED
        s = self.largest_scale(anchor, w - anchor)
        f = self.exact(anchor + s * (w - anchor))
        if f is None:  # round-off at the envelope's edge: step back inside
            f = self.exact(anchor + (s * (1.0 - 1e-9)) * (w - anchor))
        return AllocationResult(f, status, s)


__all__ = ["Allocator", "AllocationResult", "EXACT", "TORQUE_KEPT", "SCALED",
           "STATUS_LAYOUT"]
