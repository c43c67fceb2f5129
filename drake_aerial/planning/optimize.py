"""`drake-aerial plan --optimize`: a smooth flat output through timed end-effector pose
waypoints that keeps the reference within `PlanLimits` (a scenario's plan_limits), by
sequential convex programming on Drake's MathematicalProgram, stretching time where no
shape meets the limits at the given times (docs/design.md §12).

Position and (sign-aligned) quaternion components are degree-9 polynomials per segment,
through the waypoints, at rest (derivatives 1..4 zero) at the first and last waypoint and
C^4 inside; the free variables are their derivatives 1..4 at the interior waypoints. The
objective is the exact minimum snap, integral |p''''|^2 + ATTITUDE_WEIGHT |q''''|^2. The
result is a `PoseKnots` (min_continuity 4) holding every knot's derivatives 0..4:
its Hermite spline is these polynomials exactly.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw
from pydrake.solvers import ClarabelSolver, MathematicalProgram, Solve

from drake_aerial.math.jet import Jet
from drake_aerial.math.so3 import SingularConfigurationError
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.planning import min_snap
from drake_aerial.planning.constraints import (
    UNAVAILABLE, SampleConstraints, flat_output, plan_values)
from drake_aerial.planning.drake_trajectories import PoseKnots, as_joint_references
from drake_aerial.planning.limits import PlanLimits
from drake_aerial.planning.plan import Plan, ReferenceSampler, compute_plan
from drake_aerial.planning.rotor_envelope import RotorEnvelope
from drake_aerial.planning.trajectories import FLAT_ORDER, WaypointTrajectory
from drake_aerial.validation import BadInputError

#: Weight of the quaternion components' snap against the position's (m^2): a unit of
#: quaternion is about 2 rad, and a rad of attitude swings the COM by about the arm's
#: reach (~0.25 m) around the end effector.
ATTITUDE_WEIGHT = 0.25
SAMPLES_PER_SEGMENT = 16      # the constraint grid, per segment
NEAR_ACTIVE = 0.05            # a sample with some g below this is linearized
TARGET = 0.01                 # the linearized constraints ask g >= TARGET
PENALTY = 1e3                 # per unit of violation, against the normalized snap cost
FD_STEP = 1e-6                # finite-difference step in the scaled free variables
TRUST_REGION = (0.05, 1e-3, 0.5)   # initial, smallest, largest (scaled variables)
MAX_ITERATIONS = 40           # QP solves per time scaling
STALL = (6, 0.05)             # stop after this many solves without this relative progress
TIME_SCALE_STEP = 1.25        # a violating segment is stretched by this factor
MAX_REFINEMENTS = 4           # final checks that add samples to the grid


class InfeasibleTrajectoryError(RuntimeError):
    """No trajectory through the waypoints meets the limits within max_time_scale."""


@dataclass
class Waypoints:
    times: np.ndarray        # (N,)
    positions: np.ndarray    # (N, 3)
    quaternions: np.ndarray  # (N, 4) wxyz, neighbours signed alike


def trajectory_waypoints(trajectory) -> Waypoints:
    """The timed poses of a !WaypointTrajectory, or the knots of a !PoseKnots."""
    if isinstance(trajectory, WaypointTrajectory):
        times, positions = trajectory.times, trajectory.positions
        quaternions = [RollPitchYaw(r).ToQuaternion().wxyz() for r in trajectory.rpy]
    elif isinstance(trajectory, PoseKnots):
        knots = trajectory.knots()
        trajectory.validate()
        times, positions = knots.times, knots.positions
        quaternions = (knots.quaternions if knots.quaternions else
                       [RollPitchYaw(r).ToQuaternion().wxyz() for r in knots.rpy])
    else:
        raise BadInputError(f"plan --optimize needs waypoints: a !WaypointTrajectory or "
                            f"!PoseKnots trajectory, got !{type(trajectory).__name__}")
    q = np.array([Quaternion(wxyz=np.asarray(x, float) / np.linalg.norm(x)).wxyz()
                  for x in quaternions])
    for i in range(1, len(q)):
        if q[i] @ q[i - 1] < 0:
            q[i] = -q[i]
    return Waypoints(np.asarray(times, float), np.asarray(positions, float), q)


@dataclass
class MarginReport:
    name: str
    extreme: float      # the least value (kind "min": a margin) or the peak ("max": a limit)
    bound: float
    kind: str           # "min" or "max"
    time_s: float

    @property
    def satisfied(self) -> bool:
        return self.extreme >= self.bound if self.kind == "min" else \
            self.extreme <= self.bound


@dataclass
class OptimizeResult:
    trajectory: PoseKnots
    time_scale: list        # per segment: optimized duration / given duration
    iterations: int         # QP solves, all time scalings together
    time_scalings: int      # rounds of stretching
    solver: str
    solve_time_s: float
    snap_cost: float
    margins: list           # MarginReport on the final plan's samples
    plan: Plan              # compute_plan of the optimized trajectory
    duration: float         # covers the optimized times (at least the given duration)

    def to_json(self) -> dict:
        return {"times_s": list(self.trajectory.times), "time_scale": self.time_scale,
                "iterations": self.iterations, "time_scalings": self.time_scalings,
                "solver": self.solver, "solve_time_s": self.solve_time_s,
                "snap_cost": self.snap_cost, "duration_s": self.duration,
                "samples": int(len(self.plan.data)),
                "margins": [dict(dataclasses.asdict(m), satisfied=m.satisfied)
                            for m in self.margins]}


class _Problem:
    """One set of waypoint times: the layout, the snap cost and the constraint grid."""

    def __init__(self, waypoints: Waypoints, times: np.ndarray, grid: list,
                 constraints: SampleConstraints, references, initial_branches):
        values = np.concatenate([waypoints.positions, waypoints.quaternions], axis=1)
        self.layout = min_snap.knot_layout(times, values)
        weights = np.array([1.0] * 3 + [ATTITUDE_WEIGHT] * 4)
        self.H, self.b, self.c = min_snap.snap_cost(self.layout, weights)
        self.times, self.grid = times, grid          # grid: sorted (segment, u)
        self.constraints, self.references = constraints, references
        self.initial_branches = initial_branches
        M = self.layout.M.reshape(self.layout.shape + (self.layout.free,))
        self.free, self.gradients = [], []
        for i in range(len(times) - 1):
            free = self.layout.free_of_segment(i)
            B = min_snap.hermite_matrix(times[i + 1] - times[i])
            block = np.concatenate([M[i], M[i + 1]])[:, :, free]    # (10, 7, free)
            self.free.append(free)
            self.gradients.append(np.einsum("ab,bcf->acf", B, block))

    def cost(self, z) -> float:
        return float(0.5 * z @ self.H @ z + self.b @ z + self.c)

    def _flat(self, coefficients, i, u, order=FLAT_ORDER):
        h = self.times[i + 1] - self.times[i]
        t = float(self.times[i] + u * h)
        d = min_snap.polynomial_derivatives(coefficients, u * h, order)
        r_rest = (Jet(np.stack([j.jet(t, order).c for j in self.references], axis=-1))
                  if self.references else Jet(np.zeros((order + 1, 0))))
        return flat_output(t, d[:, :3], d[:, 3:], r_rest)

    def evaluate(self, z):
        """(g of every grid sample (samples, constraints), the branches at each)."""
        data = self.layout.data(z)
        coefficients = [self.layout.segment_coefficients(data, i)
                        for i in range(len(self.times) - 1)]
        g, branches, at = [], [], self.initial_branches
        for i, u in self.grid:
            raw, after = self.constraints.values(self._flat(coefficients[i], i, u), at)
            branches.append(at)
            at = after
            g.append(self.constraints.normalized(raw))
        return np.array(g), branches, coefficients

    def linearize(self, coefficients, branches, g, rows):
        """Rows (sample, constraint) of g linearized by forward differences in the free
        variables of the sample's segment: (A, g0)."""
        A = np.zeros((len(rows), self.layout.free))
        by_sample = {}
        for r, (s, k) in enumerate(rows):
            by_sample.setdefault(s, []).append((r, k))
        for s, entries in by_sample.items():
            i, u = self.grid[s]
            inputs = any(self.constraints.constraints[k].needs_inputs for _, k in entries)
            order = FLAT_ORDER if inputs else 2   # the margins need derivatives 0..2
            base = g[s]
            for column, j in enumerate(self.free[i]):
                moved = coefficients[i] + FD_STEP * self.gradients[i][:, :, column]
                raw, _ = self.constraints.values(self._flat(moved, i, u, order), branches[s],
                                                 inputs=inputs)
                step = (self.constraints.normalized(raw) - base) / FD_STEP
                for r, k in entries:
                    usable = np.isfinite(step[k]) and base[k] != UNAVAILABLE
                    A[r, j] = step[k] if usable else 0.0
        return A, np.array([g[s, k] for s, k in rows])


def _solve_qp(problem: _Problem, z0, rows, A, g0, radius, cost_scale):
    """min snap/cost_scale + PENALTY sum(s) s.t. g0 + A (z - z0) + s >= TARGET, s >= 0,
    |z - z0| <= radius (radius None: the unconstrained minimum snap)."""
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(problem.layout.free, "z")
    prog.AddQuadraticCost(problem.H / cost_scale, problem.b / cost_scale, z, is_convex=True)
    if radius is not None:
        prog.AddBoundingBoxConstraint(z0 - radius, z0 + radius, z)
    if rows:
        s = prog.NewContinuousVariables(len(rows), "s")
        prog.AddLinearCost(PENALTY * np.ones(len(rows)), s)
        prog.AddBoundingBoxConstraint(0.0, np.inf, s)
        prog.AddLinearConstraint(np.hstack([A, np.eye(len(rows))]), TARGET - g0 + A @ z0,
                                 np.full(len(rows), np.inf), np.concatenate([z, s]))
    solver = ClarabelSolver()
    result = solver.Solve(prog) if solver.available() and solver.enabled() else Solve(prog)
    if not result.is_success():
        raise InfeasibleTrajectoryError(f"the QP solver {result.get_solver_id().name()} "
                                        f"failed ({result.get_solution_result()})")
    return result.GetSolution(z), result.get_solver_id().name()


def _merit(problem, z, g, cost_scale) -> float:
    return problem.cost(z) / cost_scale + PENALTY * _violation(g)


def _scp(problem: _Problem, budget: int):
    """Sequential convex programming from the minimum snap: (z, g, QP solves, solver)."""
    if problem.layout.free == 0:
        z = np.zeros(0)
        g, _, _ = problem.evaluate(z)
        return z, g, 0, "none (no free variables)"
    z, solver = _solve_qp(problem, None, [], None, None, None, 1.0)
    cost_scale = max(problem.cost(z), 1e-9)
    g, branches, coefficients = problem.evaluate(z)
    flagged = set()
    radius, solves = TRUST_REGION[0], 1
    best, since = _violation(g), 0
    while (solves < budget and np.min(g) < 0.0 and radius >= TRUST_REGION[1]
           and since < STALL[0]):
        flagged |= {(s, k) for s, k in zip(*np.nonzero(g < NEAR_ACTIVE))}
        rows = sorted(flagged)
        A, g0 = problem.linearize(coefficients, branches, g, rows)
        candidate, solver = _solve_qp(problem, z, rows, A, g0, radius, cost_scale)
        solves += 1
        g_new, branches_new, coefficients_new = problem.evaluate(candidate)
        # The trust-region ratio: the merit's actual decrease over the one the linear
        # model predicts (the rows not linearized are predicted unchanged).
        merit = _merit(problem, z, g, cost_scale)
        predicted = g.copy()
        predicted[tuple(np.array(rows).T)] = g0 + A @ (candidate - z)
        expected = merit - _merit(problem, candidate, predicted, cost_scale)
        actual = merit - _merit(problem, candidate, g_new, cost_scale)
        if actual > 0.0:
            z, g, branches, coefficients = candidate, g_new, branches_new, coefficients_new
            if expected > 0.0 and actual > 0.75 * expected:
                radius = min(2.0 * radius, TRUST_REGION[2])
            elif expected > 0.0 and actual < 0.25 * expected:
                radius *= 0.5
        else:
            radius *= 0.5
        since += 1
        if _violation(g) < (1.0 - STALL[1]) * best:
            best, since = _violation(g), 0
    return z, g, solves, solver


def _violation(g) -> float:
    return float(np.sum(np.maximum(0.0, -g)))


def _grid(segments: int, count: int, extra=()) -> list:
    grid = {(i, j / count) for i in range(segments) for j in range(count)}
    grid.add((segments - 1, 1.0))
    return sorted(grid | set(extra))


def _knots(problem: _Problem, z) -> PoseKnots:
    data = problem.layout.data(z)           # (knots, orders, 7)
    return PoseKnots(
        times=problem.times.tolist(), positions=data[:, 0, :3].tolist(),
        position_derivatives=data[:, 1:, :3].tolist(),
        quaternions=data[:, 0, 3:].tolist(), quaternion_derivatives=data[:, 1:, 3:].tolist(),
        min_continuity=FLAT_ORDER)


def _segment_of(times, t) -> tuple[int, float]:
    i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2))
    return i, float(np.clip((t - times[i]) / (times[i + 1] - times[i]), 0.0, 1.0))


def optimize_plan(parameters: AerialManipulatorParameters, trajectory, joint_references,
                  limits: PlanLimits, *, duration: float, time_step: float,
                  initial_branches: tuple[float, float],
                  model_url: str | None = None, allocator=None) -> OptimizeResult:
    """The optimized trajectory through the waypoints of ``trajectory`` (a
    WaypointTrajectory or PoseKnots) within ``limits``, the plan over at least
    [0, duration] checked on samples ``time_step`` apart (the other arguments as
    plan.compute_plan's; ``allocator``: a rotor platform's, whose every rotor is kept
    within its thrust bounds on every sample, margin_rotor >= limits.min_rotor_margin);
    raises ValueError on bad input and InfeasibleTrajectoryError (one line) when no
    trajectory meets the limits. The limits' 0 entries (and an unset min_rotor_margin)
    are derived from the model and the platform (PlanLimits.resolved)."""
    start = time.perf_counter()
    waypoints = trajectory_waypoints(trajectory)
    sampler = ReferenceSampler(parameters, initial_branches, model_url=model_url)
    envelope = None if allocator is None else RotorEnvelope(allocator)
    limits = limits.resolved(sampler.parameters, thrust_ranges=None if envelope is None
                             else envelope.f_max - envelope.f_min)
    constraints = SampleConstraints(sampler, limits, envelope)
    n = sampler.parameters.n
    references = as_joint_references(joint_references, n - 1)
    given = np.diff(waypoints.times)
    scale = np.ones(given.size)
    _check_ends(waypoints, constraints, references, sampler.initial_branches)
    extra, count = set(), SAMPLES_PER_SEGMENT
    iterations = scalings = refinements = 0
    while True:
        times = waypoints.times[0] + np.concatenate([[0.0], np.cumsum(given * scale)])
        problem = _Problem(waypoints, times, _grid(given.size, count, extra), constraints,
                           references, sampler.initial_branches)
        z, g, solves, solver = _scp(problem, MAX_ITERATIONS)
        iterations += solves
        if np.min(g) >= 0.0:
            knots = _knots(problem, z)
            covered = max(duration, float(times[-1]))
            try:
                plan = compute_plan(parameters, knots, references, duration=covered,
                                    time_step=time_step, initial_branches=initial_branches,
                                    model_url=model_url, allocator=allocator)
                plan.limits = limits
            except SingularConfigurationError:
                plan = None
            violated = _plan_violations(plan, constraints)
            if plan is not None and not violated.size:
                break
            refinements += 1
            if refinements > MAX_REFINEMENTS:
                raise InfeasibleTrajectoryError(
                    "the trajectory meets the limits on the optimizer's grid but not on "
                    "the plan's samples after refining the grid")
            if plan is None:
                count *= 2
            else:
                extra |= {_segment_of(times, t) for t in plan.column("t")[violated]}
            continue
        bad = sorted({problem.grid[s][0] for s in np.flatnonzero(np.min(g, axis=1) < 0)})
        grown = [i for i in bad if scale[i] < limits.max_time_scale]
        if not grown:
            worst = np.unravel_index(np.argmin(g), g.shape)
            c = constraints.constraints[worst[1]]
            i, u = problem.grid[worst[0]]
            at = times[i] + u * (times[i + 1] - times[i])
            raise InfeasibleTrajectoryError(
                f"no trajectory meets {_field(c.name)} within max_time_scale="
                f"{limits.max_time_scale:g}: {c.name} reaches {_value(c, g[worst]):.4g} "
                f"against {c.bound:g} in segment {i} at t={at:.4g} s "
                f"(stretch the waypoint times or relax the limit)")
        for i in grown:
            scale[i] = min(scale[i] * TIME_SCALE_STEP, limits.max_time_scale)
        scalings += 1
    margins = _margins(plan, constraints)
    return OptimizeResult(
        trajectory=knots, time_scale=scale.tolist(), iterations=iterations,
        time_scalings=scalings, solver=solver, solve_time_s=time.perf_counter() - start,
        snap_cost=problem.cost(z), margins=margins, plan=plan, duration=covered)


def _check_ends(waypoints, constraints, references, branches) -> None:
    """At rest at the first waypoint (and at the last, when the joint references are
    constant) the reference is fixed: a limit violated there fails at once."""
    ends = [(0, 0.0, "first")]
    if all(getattr(r, "amplitude", 1.0) == 0.0 or getattr(r, "frequency", 1.0) == 0.0
           for r in references):
        ends.append((len(waypoints.times) - 2, 1.0, "last"))
    problem = _Problem(waypoints, waypoints.times, [(i, u) for i, u, _ in ends],
                       constraints, references, branches)
    g, _, _ = problem.evaluate(np.zeros(problem.layout.free))
    for (_, _, which), row in zip(ends, g):
        k = int(np.argmin(row))
        if row[k] < 0.0:
            c = constraints.constraints[k]
            raise InfeasibleTrajectoryError(
                f"at the {which} waypoint, at rest, {c.name} is {_value(c, row[k]):.4g} "
                f"against {_limit(c)}: no trajectory through "
                "the waypoints can change that (move the waypoint or relax the limit)")


def _limit(constraint) -> str:
    """The limit and its bound, as the scenario gives them."""
    return f"{_field(constraint.name)}={constraint.bound:g}"


def _field(name: str) -> str:
    """The limit a constraint keeps, as the scenario names it."""
    if name == "margin_rotor":
        return ("the rotors' thrust bounds (platform.rotors[*].thrust_min, thrust_max) "
                "with plan_limits.min_rotor_margin")
    return "plan_limits." + {
        "margin_tilt": "min_tilt_margin", "margin_force": "min_force_margin",
        "net_force_fraction": "min_net_force_fraction", "base_force": "max_base_force",
        "base_torque": "max_base_torque", "base_rate": "max_base_rate",
        "base_step_rate": "max_base_rate"}.get(name, "max_joint_torque")


def _value(constraint, g: float) -> float:
    """The raw value of a normalized g."""
    if constraint.kind == "min":
        return constraint.bound + g * constraint.scale
    return constraint.bound - g * constraint.scale


def _plan_violations(plan, constraints: SampleConstraints) -> np.ndarray:
    if plan is None:
        return np.zeros(0, int)
    values = plan_values(plan, constraints.plan_checks, constraints.weight)
    ok = np.array([[c.normalized(v) >= 0.0 for c, v in zip(constraints.plan_checks, row)]
                   for row in values])
    return np.flatnonzero(~np.all(ok, axis=1))


def _margins(plan: Plan, constraints: SampleConstraints) -> list:
    values = plan_values(plan, constraints.plan_checks, constraints.weight)
    t = plan.column("t")
    result = []
    for k, c in enumerate(constraints.plan_checks):
        i = int(np.argmin(values[:, k]) if c.kind == "min" else np.argmax(values[:, k]))
        result.append(MarginReport(name=c.name, extreme=float(values[i, k]),
                                   bound=c.bound, kind=c.kind, time_s=float(t[i])))
    return result
