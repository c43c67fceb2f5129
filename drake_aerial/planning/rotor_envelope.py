"""The rotor thrusts of a reference's feed-forward wrench and its margin to the thrust
bounds (pure math; docs/design.md §12).

A platform's allocation maps the thrusts f (N) to the base wrench w = B f = (<F0, z1>,
<F0, z1_perp>, tau0) within f_min <= f <= f_max. The margin of a wrench is that of the
best exact solution:

    margin(w) = max over f with B f = w of min_i min(f_i - f_min,i, f_max,i - f_i),

the least distance (N) to a thrust bound over the rotors of the thrusts that make w and
stay farthest inside their bounds. It is >= 0 exactly where w is inside the envelope
(some admissible f makes it) and negative outside, where -margin is how far past its
bound the best exact solution has to drive some rotor. It is concave and piecewise
linear in w (a parametric linear program), so a constraint margin >= 0 is convex in w.
With B^+ w the least-norm solution and the rows of Z a basis of B's null space,
f = B^+ w + Z^T c: for N = 5 there is no c (the unique solution), for N = 6 the
maximum over the scalar c is in closed form (at a crossing of two of the 2N lines), for
N >= 7 it is a linear program (Drake's MathematicalProgram).

The thrusts a plan shows are the allocation's (`math.allocation.Allocator.allocate`):
the exact solution inside the envelope, what the allocation's priority gives outside
(flagged).
"""

from __future__ import annotations

import numpy as np

from drake_aerial.math.allocation import EXACT, Allocator

#: The thrust columns' flag: 0 inside the envelope, 1 where the allocation could not
#: make the wrench exactly.
INSIDE, OUTSIDE = 0.0, 1.0


class RotorEnvelope:
    """The margin of wrenches to one platform's thrust bounds, and their allocation."""

    def __init__(self, allocator: Allocator):
        self.allocator = allocator
        B = np.asarray(allocator.B, dtype=float)
        self.B = B
        self.f_min = np.asarray(allocator.f_min, dtype=float)
        self.f_max = np.asarray(allocator.f_max, dtype=float)
        self.count = B.shape[1]
        self.pinv = allocator.pinv              # B^+
        self.null = allocator.null              # (N - 5) x N, orthonormal rows
        #: The constraint's scale (N): half the narrowest thrust range.
        self.scale = 0.5 * float(np.min(self.f_max - self.f_min))

    def best(self, w) -> tuple[float, np.ndarray]:
        """(margin(w), the best exact thrusts f, B f = w)."""
        f0 = self.pinv @ np.asarray(w, dtype=float)
        if self.null.shape[0] == 0:
            return _least_distance(f0, self.f_min, self.f_max), f0
        if self.null.shape[0] == 1:
            c = self._best_coefficient(f0, self.null[0])
            f = f0 + c * self.null[0]
            return _least_distance(f, self.f_min, self.f_max), f
        return self._linear_program(np.asarray(w, dtype=float), f0)

    def margin(self, w) -> float:
        return self.best(w)[0]

    def _best_coefficient(self, f0, n) -> float:
        """The c maximizing the least of the 2N lines a_k + b_k c (the distances of
        f0 + c n to the lower and to the upper bounds): at a crossing of a rising and a
        falling line (both exist: each rotor with n_i != 0 gives one of each)."""
        a = np.concatenate([f0 - self.f_min, self.f_max - f0])
        b = np.concatenate([n, -n])
        rising, falling = b > 0, b < 0
        if not rising.any():
            return 0.0
        ar, br = a[rising][:, None], b[rising][:, None]
        af, bf = a[falling][None, :], b[falling][None, :]
        candidates = ((af - ar) / (br - bf)).ravel()
        values = np.min(a[:, None] + b[:, None] * candidates[None, :], axis=0)
        return float(candidates[int(np.argmax(values))])

    def _linear_program(self, w, f0) -> tuple[float, np.ndarray]:
        """N >= 7: max t s.t. B f = w, f - f_min >= t, f_max - f >= t."""
        from pydrake.solvers import MathematicalProgram, Solve
        prog = MathematicalProgram()
        f = prog.NewContinuousVariables(self.count, "f")
        t = prog.NewContinuousVariables(1, "t")[0]
        prog.AddLinearEqualityConstraint(self.B, w, f)
        for i in range(self.count):
            prog.AddLinearConstraint(f[i] - t >= self.f_min[i])
            prog.AddLinearConstraint(f[i] + t <= self.f_max[i])
        prog.AddLinearCost(-t)
        # The margin is at most half the narrowest range: the program is bounded.
        result = Solve(prog)
        if not result.is_success():
            return -np.inf, f0
        best = result.GetSolution(f)
        return _least_distance(best, self.f_min, self.f_max), best

    def thrusts(self, w) -> tuple[np.ndarray, float]:
        """(the allocation's thrusts for w, INSIDE or OUTSIDE): the exact solution
        inside the envelope; outside, the allocation's (its wrench differs from w)."""
        w = np.asarray(w, dtype=float)
        result = self.allocator.allocate(w)
        return np.asarray(result.thrusts, float), INSIDE if result.status == EXACT else OUTSIDE

    def rotor_columns(self, w) -> np.ndarray:
        """The plan's rotor columns of one sample: thrust_1..N, rotor_outside,
        margin_rotor."""
        f, flag = self.thrusts(w)
        return np.concatenate([f, [flag, self.margin(w)]])


def _least_distance(f, f_min, f_max) -> float:
    return float(np.min(np.minimum(f - f_min, f_max - f)))


def rotor_columns(count: int) -> list[str]:
    return [f"thrust_{i}" for i in range(1, count + 1)] + ["rotor_outside", "margin_rotor"]

