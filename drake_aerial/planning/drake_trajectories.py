"""Drake trajectories as the flat output: the end-effector pose from a `PiecewisePose`
(or a position `Trajectory` with a rotation trajectory) and the joint references from
`Trajectory` objects, with derivatives 0..4 taken from the trajectories themselves.

Continuity (docs/design.md §11): order k of y1 feeds the reference the paper builds from
it: the COM acceleration and so the base force and attitude (k = 2), the desired base
rate (k = 3) and the feed-forward torques (k = 4). At a knot where the trajectory is only
C^j, derivatives j + 1 .. 4 step: the matching references step, and the impulse the next
order would carry is missing. `DrakePoseTrajectory` refuses a knot below `min_continuity`
(default 2: a continuous base force and attitude) with an error naming the knot.

`PoseKnots` is the scenario form (``!PoseKnots``; the former tag ``!DrakeTrajectory`` is
still read): knots, with optional derivatives for a Hermite spline, turned into the Drake
trajectories above. `JointKnots` is the same for a joint reference.
"""


import functools
import math
from dataclasses import dataclass, field, fields
from fractions import Fraction
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RollPitchYaw
from pydrake.polynomial import Polynomial
from pydrake.trajectories import (
    BsplineTrajectory, PiecewisePolynomial, PiecewisePose, PiecewiseQuaternionSlerp,
    Trajectory)

from drake_aerial.math.jet import Jet, rotation_about_axis
from drake_aerial.planning import drake_trajectory_kernels as kernels
from drake_aerial import yaml_input
from drake_aerial.planning.trajectories import (
    FLAT_ORDER, JointTrajectory, PoseTrajectory, check_waypoint_count, compiled_joints)
from drake_aerial.validation import BadInputError

#: Default least continuity at an interior knot: C^2 keeps the COM acceleration, and so
#: the base force and the desired base attitude, continuous.
DEFAULT_CONTINUITY = 2
#: A unit-quaternion spline whose components shrink below this norm is refused: its
#: normalization (and the attitude) would turn too fast there.
MIN_QUATERNION_NORM = 0.1
_RELATIVE_JUMP = 1e-7   # a derivative "jumps" when sides differ by more than this


class ContinuityError(BadInputError):
    """A trajectory is less continuous at a knot than required."""


# ----- Hermite splines ------------------------------------------------------------------
def hermite_spline(times, derivatives) -> PiecewisePolynomial:
    """The piecewise polynomial of degree 2K - 1 through knots given with derivatives
    0..K-1: ``derivatives[i][k]`` is the k-th derivative (a vector) at ``times[i]``.
    C^(K-1) at every knot; K = 5 (orders 0..4) gives degree 9, C^4.

    Each segment's coefficients are those of the exact interpolant of the given doubles,
    each rounded once (the same on every CPU): what is left at a knot is the rounding of
    evaluating the monomial form there, about eps * sum_j |c_j| j!/(j-k)! h^(j-k) in the
    k-th derivative, which grows like h^-k on a short segment."""
    times = np.asarray(times, float)
    d = np.asarray(derivatives, float)
    if d.ndim == 2:
        d = d[:, :, np.newaxis]
    if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
        raise BadInputError(
            f"times={times.tolist()!r} must be >= 2 strictly increasing values")
    if d.ndim != 3 or d.shape[0] != times.size or d.shape[1] < 1:
        raise BadInputError(f"derivatives must be [knot][order][component] with one entry "
                            f"per knot ({times.size}), got shape {d.shape}")
    count, rows = d.shape[1], d.shape[2]
    degree = 2 * count - 1
    factorials = [math.factorial(k) for k in range(degree + 1)]
    closing = _closing_inverse(count)
    # In u = (t - t_i) / h: the lower coefficients are the left knot's Taylor
    # coefficients; the upper ones close the gap to the right knot's derivatives
    # (derivatives in u are h^k times those in t). Rational arithmetic, exact from the
    # data to the rounding of each coefficient in t: a floating-point solve adds its own
    # rounding (twice the evaluation's at degree 9, and it differs between CPUs), and the
    # same interpolant as a linear map of the data (min_snap.hermite_matrix, which the
    # optimizer needs) loses about four digits of the snap at degree 13. h is the double
    # Drake evaluates the segment's right end at (t_(i+1) - t_i).
    segments = []
    for i in range(times.size - 1):
        h = Fraction(float(times[i + 1] - times[i]))
        powers = [h ** j for j in range(degree + 1)]
        matrix = np.empty((rows, 1), dtype=object)
        for r in range(rows):
            lower = [Fraction(float(d[i, k, r])) * powers[k] / factorials[k]
                     for k in range(count)]
            gap = [Fraction(float(d[i + 1, k, r])) * powers[k]
                   - sum(lower[j] * (factorials[j] // factorials[j - k])
                         for j in range(k, count))
                   for k in range(count)]
            upper = [sum(closing[a][b] * gap[b] for b in range(count)) for a in range(count)]
            matrix[r, 0] = Polynomial([float(c / powers[j])
                                       for j, c in enumerate(lower + upper)])
        segments.append(matrix)
    return PiecewisePolynomial(segments, times.tolist())


@functools.lru_cache(maxsize=None)
def _closing_inverse(count: int) -> tuple[tuple[Fraction, ...], ...]:
    """The exact inverse of the map from the upper coefficients a_count..a_(2 count - 1)
    of a polynomial in u to their part of its derivatives 0..count-1 at u = 1, entry
    (k, j) = j!/(j-k)! (Gauss-Jordan on Fractions)."""
    rows = [[Fraction(math.factorial(j), math.factorial(j - k))
             for j in range(count, 2 * count)] + [Fraction(int(m == k)) for m in range(count)]
            for k in range(count)]
    for c in range(count):
        pivot = next(r for r in range(c, count) if rows[r][c] != 0)
        rows[c], rows[pivot] = rows[pivot], rows[c]
        rows[c] = [x / rows[c][c] for x in rows[c]]
        for r in range(count):
            factor = rows[r][c]
            if r != c and factor != 0:
                rows[r] = [x - factor * y for x, y in zip(rows[r], rows[c])]
    return tuple(tuple(row[count:]) for row in rows)


# ----- continuity at knots --------------------------------------------------------------
def _jump_order(left: list, right: list) -> int | None:
    """The first order whose one-sided values differ, or None."""
    for k, (a, b) in enumerate(zip(left, right)):
        a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
        if np.max(np.abs(a - b)) > _RELATIVE_JUMP * max(1.0, np.max(np.abs(a)),
                                                        np.max(np.abs(b))):
            return k
    return None


def knot_continuity(trajectory, max_order: int = FLAT_ORDER) -> list[tuple[float, int]]:
    """(time, j) for every interior knot where the trajectory is only C^j, j < max_order
    (j = -1: the value itself jumps). Exact for a PiecewisePolynomial (each side from its
    own segment), a PiecewiseQuaternionSlerp (rate per segment) and a BsplineTrajectory
    (knot multiplicity); any other piecewise trajectory is compared just left of each
    break. A trajectory without segments is taken as smooth."""
    if isinstance(trajectory, PiecewisePolynomial):  # each side from its own segment
        return _compare_sides(
            trajectory.get_segment_times(), max_order,
            lambda i, t, k: trajectory.slice(i - 1, 1).EvalDerivative(t, k),
            lambda i, t, k: trajectory.slice(i, 1).EvalDerivative(t, k))
    if isinstance(trajectory, PiecewiseQuaternionSlerp):  # one rate per segment
        breaks = trajectory.get_segment_times()
        return [(t, 0) for t, _ in _compare_sides(
            breaks, 0,
            lambda i, t, k: trajectory.angular_velocity(0.5 * (breaks[i - 1] + t)),
            lambda i, t, k: trajectory.angular_velocity(0.5 * (t + breaks[i + 1])))]
    if isinstance(trajectory, BsplineTrajectory):
        degree = trajectory.basis().order() - 1
        knots = np.asarray(trajectory.basis().knots())
        inner = knots[(knots > trajectory.start_time()) & (knots < trajectory.end_time())]
        values, counts = np.unique(inner, return_counts=True)
        return [(float(t), degree - int(c)) for t, c in zip(values, counts)
                if degree - int(c) < max_order]
    if hasattr(trajectory, "get_segment_times"):
        return _compare_sides(
            trajectory.get_segment_times(), max_order,
            lambda i, t, k: trajectory.EvalDerivative(t - 1e-9 * max(1.0, abs(t)), k),
            lambda i, t, k: trajectory.EvalDerivative(t, k))
    return []


def _compare_sides(breaks, max_order: int, left, right) -> list[tuple[float, int]]:
    """(t, j) at the interior breaks where ``left(i, t, k)`` and ``right(i, t, k)`` (the
    k-th derivative from each side of break i) agree to order j only."""
    result = []
    for i in range(1, len(breaks) - 1):
        t = breaks[i]
        j = _jump_order([left(i, t, k) for k in range(max_order + 1)],
                        [right(i, t, k) for k in range(max_order + 1)])
        if j is not None:
            result.append((t, j - 1))
    return result


def _check_knots(trajectory, what: str, min_continuity: int) -> None:
    for t, j in knot_continuity(trajectory, max_order=min_continuity):
        if j < min_continuity:
            if hasattr(trajectory, "get_segment_times"):
                i = int(np.argmin(np.abs(np.asarray(trajectory.get_segment_times()) - t)))
                where = f" (between segments {i - 1} and {i})"
            else:  # a B-spline: its knot vector, not segments
                where = " (a repeated knot)"
            level = "discontinuous" if j < 0 else f"only C^{j}"
            raise ContinuityError(
                f"{what} is {level} at its knot t={t:.6g} s{where}, below "
                f"min_continuity={min_continuity}: {_consequence(j + 1)} there (smooth it, "
                "or lower min_continuity)")


def _consequence(order: int) -> str:
    """What a step of y1's derivative of this order does (docs/design.md §11)."""
    return {0: "the pose itself jumps",
            1: "the reference velocity would step",
            2: "the base force and the desired base attitude would step",
            3: "the desired base rate would step",
            4: "the feed-forward torques would step"}.get(order, "a derivative steps")


# ----- the pose and the joints as jets --------------------------------------------------
def _quaternion_rotation(q: Jet) -> Jet:
    """R(q / |q|) of a quaternion jet (w, x, y, z): the rational map, exact to any order."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    rows = [[w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z]]
    R = Jet(np.stack([np.stack([e.c for e in row], axis=-1) for row in rows], axis=-2))
    norm2 = w * w + x * x + y * y + z * z
    return R * norm2.reciprocal().reshape(1, 1)


def _held(t: float, trajectory) -> tuple[float, bool]:
    """t clamped to the trajectory's range, and whether it was outside (held at rest)."""
    start, end = trajectory.start_time(), trajectory.end_time()
    clamped = min(max(t, start), end)
    return clamped, clamped != t


def _vector_jet(trajectory, t: float, order: int) -> Jet:
    t, held = _held(t, trajectory)
    value = np.asarray(trajectory.value(t), float).ravel()
    if held:
        return Jet.constant(value, order)
    return Jet.from_derivatives([value] + [
        np.asarray(trajectory.EvalDerivative(t, k), float).ravel()
        for k in range(1, order + 1)])


class DrakePoseTrajectory:
    """The end-effector pose h_t,d(t) from Drake trajectories, as the flat-output source's
    ``pose_trajectory``.

    ``position``: a 3 x 1 `Trajectory` of p_WE (a PiecewisePolynomial, a
    BsplineTrajectory, ...), or a `PiecewisePose` (then ``rotation`` is its orientation).
    ``rotation``: a `PiecewiseQuaternionSlerp` of R_WE (its angular velocity is constant
    on each segment), or a 4 x 1 `Trajectory` of quaternion components (w, x, y, z),
    normalized when evaluated (so any smooth spline of them is a smooth attitude).

    Derivatives 0..4 come from the trajectories (`EvalDerivative`). Before the start and
    after the end the pose is held, at rest. Interior knots below ``min_continuity``
    (0..4; docs/design.md §11) raise a ContinuityError naming the knot.
    """

    def __init__(self, position, rotation=None, *,
                 min_continuity: int = DEFAULT_CONTINUITY):
        if isinstance(position, PiecewisePose):
            if rotation is not None:
                raise BadInputError(
                    "a PiecewisePose carries its orientation: pass no rotation")
            position, rotation = (position.get_position_trajectory(),
                                  position.get_orientation_trajectory())
        if not isinstance(position, Trajectory) or (position.rows(), position.cols()) != (3, 1):
            raise BadInputError(f"position must be a 3 x 1 pydrake Trajectory (or a "
                                f"PiecewisePose), got {_describe(position)}")
        if isinstance(rotation, PiecewiseQuaternionSlerp):
            self._slerp = True
        elif isinstance(rotation, Trajectory) and (rotation.rows(), rotation.cols()) == (4, 1):
            self._slerp = False
        else:
            raise BadInputError(f"rotation must be a PiecewiseQuaternionSlerp or a 4 x 1 "
                                f"Trajectory of quaternions (w, x, y, z), got "
                                f"{_describe(rotation)}")
        if not (isinstance(min_continuity, int) and 0 <= min_continuity <= FLAT_ORDER):
            raise BadInputError(f"min_continuity={min_continuity!r} must be an integer in "
                                f"0..{FLAT_ORDER}")
        self.position, self.rotation = position, rotation
        self.min_continuity = min_continuity

    def validate(self) -> "DrakePoseTrajectory":
        """Raises ContinuityError at a knot below min_continuity, BadInputError for a
        quaternion spline that passes near zero."""
        _check_knots(self.position, "the position trajectory", self.min_continuity)
        _check_knots(self.rotation, "the rotation trajectory", self.min_continuity)
        if not self._slerp:
            _check_quaternion_norm(self.rotation)
        return self

    def start_time(self) -> float:
        return max(self.position.start_time(), self.rotation.start_time())

    def end_time(self) -> float:
        return min(self.position.end_time(), self.rotation.end_time())

    def pose(self, t: float, order: int = FLAT_ORDER) -> tuple[Jet, Jet]:
        """(R_WE, p_WE) as jets of the given order at time t."""
        return self._rotation_jet(t, order), _vector_jet(self.position, t, order)

    def _rotation_jet(self, t: float, order: int) -> Jet:
        if not self._slerp:
            return _quaternion_rotation(_vector_jet(self.rotation, t, order))
        t, held = _held(t, self.rotation)
        R = self.rotation.orientation(t).rotation()
        w = np.asarray(self.rotation.angular_velocity(t), float).ravel()
        rate = float(np.linalg.norm(w))
        if held or rate == 0.0:
            return Jet.constant(R, order)
        # Constant world-frame rate on the segment: R(t + s) = exp(s hat(w)) R(t).
        angle = Jet.from_derivatives([0.0, rate] + [0.0] * (order - 1))
        return rotation_about_axis(w / rate, angle) @ R

    def compiled(self):
        """t -> (R_WE derivatives (K, 9), p_WE derivatives (K, 3)), K = FLAT_ORDER + 1, as
        compiled calls (`drake_trajectory_kernels`) from the trajectories' tables: for a
        PiecewisePolynomial position with a slerp or PiecewisePolynomial rotation; None
        for other kinds (their readable `pose` is used)."""
        position = _compiled_polynomial(self.position)
        if position is None:
            return None
        count = FLAT_ORDER + 1
        if self._slerp:
            breaks, rotations, rates = slerp_table(self.rotation)
            rotation = lambda t: kernels.slerp_rotation(t, breaks, rotations, rates, count)  # noqa: E731
        else:
            quaternion = _compiled_polynomial(self.rotation)
            if quaternion is None:
                return None
            rotation = lambda t: kernels.quaternion_rotation(quaternion(t))  # noqa: E731
        return lambda t: (rotation(t), position(t))

    def compiled_flat_output(self, joints: list):
        """The compiled pose (`compiled`) and joints (`trajectories.compiled_joints`),
        packed; None when either has no compiled form."""
        pose, joint_block = self.compiled(), compiled_joints(joints)
        if pose is None or joint_block is None:
            return None

        def packed(t):
            R, p = pose(float(t))
            return np.concatenate((R.ravel(), p.ravel(), joint_block(float(t)).ravel()))
        return packed

    def check_run(self, duration: float) -> None:
        """A run over [0, duration] that starts before the trajectory or ends after it
        holds the pose there; that is only as continuous as min_continuity asks if the
        trajectory is at rest at that end (ContinuityError otherwise)."""
        _check_held_ends("the pose trajectory", self.pose, self.start_time(),
                         self.end_time(), duration, self.min_continuity)


def _check_held_ends(what: str, evaluate, start: float, end: float, duration: float,
                     min_continuity: int) -> None:
    """``evaluate(t, order)`` gives jets; at an end inside [0, duration] every derivative
    1..min_continuity must vanish."""
    for t, inside, verb in ((start, start > 0.0, "starts"), (end, end < duration, "ends")):
        if not inside:
            continue
        jets = evaluate(t, min_continuity)
        for k in range(1, min_continuity + 1):
            size = max(float(np.max(np.abs(jet.derivative_value(k)))) for jet in jets)
            if size > _RELATIVE_JUMP:
                raise ContinuityError(
                    f"{what} {verb} at t={t:.6g} s, inside the run [0, {duration:.6g}] s, "
                    f"where it is held, but its derivative of order {k} is {size:.3g} "
                    f"there, not 0: {_consequence(k)} (cover the run, come to rest, or "
                    "lower min_continuity)")


class DrakeJointReference:
    """One joint reference r_j,d(t) from a 1 x 1 Drake `Trajectory` (held outside its
    range), as a `JointReference` is used: ``jet(t, order)``."""

    def __init__(self, trajectory, *, min_continuity: int = DEFAULT_CONTINUITY):
        if not isinstance(trajectory, Trajectory) or trajectory.cols() != 1 \
                or trajectory.rows() != 1:
            raise BadInputError(f"a joint reference trajectory must be 1 x 1, got "
                                f"{_describe(trajectory)}")
        self.trajectory, self.min_continuity = trajectory, min_continuity

    def validate(self) -> "DrakeJointReference":
        _check_knots(self.trajectory, "a joint reference trajectory", self.min_continuity)
        return self

    def jet(self, t: float, order: int = FLAT_ORDER) -> Jet:
        return _vector_jet(self.trajectory, t, order)[0]

    def compiled(self):
        """t -> derivatives (K, 1) as one compiled call, for a PiecewisePolynomial; None
        otherwise."""
        return _compiled_polynomial(self.trajectory)

    def check_run(self, duration: float) -> None:
        """As DrakePoseTrajectory.check_run, for this joint."""
        _check_held_ends("a joint reference trajectory", lambda t, k: [self.jet(t, k)],
                         self.trajectory.start_time(), self.trajectory.end_time(), duration,
                         self.min_continuity)


def polynomial_table(trajectory: PiecewisePolynomial) -> tuple[np.ndarray, np.ndarray]:
    """(breaks, coefficients (segments, degree + 1, rows)) of a column PiecewisePolynomial:
    segment i is sum_j coefficients[i, j] (t - breaks[i])^j."""
    breaks = np.asarray(trajectory.get_segment_times(), float)
    segments, rows = trajectory.get_number_of_segments(), trajectory.rows()
    polynomials = [trajectory.getPolynomialMatrix(i) for i in range(segments)]
    coefficients = [[np.atleast_1d(P[r, 0].GetCoefficients()) for r in range(rows)]
                    for P in polynomials]
    size = max(c.size for segment in coefficients for c in segment)
    table = np.zeros((segments, size, rows))
    for i, segment in enumerate(coefficients):
        for r, c in enumerate(segment):
            table[i, :c.size, r] = c
    return breaks, table


def slerp_table(slerp: PiecewiseQuaternionSlerp) -> tuple[np.ndarray, np.ndarray,
                                                          np.ndarray]:
    """(breaks, R at each break (S + 1, 3, 3), world-frame rate of each segment (S, 3))."""
    breaks = np.asarray(slerp.get_segment_times(), float)
    rotations = np.array([slerp.orientation(t).rotation() for t in breaks])
    rates = np.array([np.asarray(slerp.angular_velocity(0.5 * (a + b)), float).ravel()
                      for a, b in zip(breaks[:-1], breaks[1:])])
    return breaks, rotations, rates


def _compiled_polynomial(trajectory):
    if not isinstance(trajectory, PiecewisePolynomial) or trajectory.cols() != 1:
        return None
    breaks, table = polynomial_table(trajectory)
    count = FLAT_ORDER + 1
    return lambda t: kernels.polynomial_derivatives(t, breaks, table, count)


def as_pose_trajectory(trajectory) -> PoseTrajectory:
    """A pose kind as the source uses it: the shipped families and DrakePoseTrajectory
    as they are, PoseKnots as its Drake trajectories, a PiecewisePose wrapped."""
    if isinstance(trajectory, PiecewisePose):
        return DrakePoseTrajectory(trajectory)
    if isinstance(trajectory, PoseKnots):
        return trajectory.to_drake()
    if not isinstance(trajectory, PoseTrajectory):
        raise BadInputError(f"the end-effector trajectory must be a !ScrewTrajectory, "
                            f"!WaypointTrajectory, !PoseKnots, a DrakePoseTrajectory or a "
                            f"PiecewisePose, got {_describe(trajectory)}")
    return trajectory


def as_joint_references(references, count: int | None = None) -> list:
    """The joint references of joints 2..n: JointTrajectory entries as they are, 1 x 1
    Drake trajectories wrapped, or one (n - 1) x 1 trajectory split by rows. ``count``
    (n - 1), when given, is checked."""
    if isinstance(references, Trajectory):
        if references.cols() != 1 or (count is not None and references.rows() != count):
            raise BadInputError(f"a joint reference trajectory must be (n - 1) x 1"
                                f"{'' if count is None else f' = {count} x 1'}, got "
                                f"{_describe(references)}")
        return [DrakeJointReference(_row(references, r)) for r in range(references.rows())]
    result = []
    for reference in references:
        if isinstance(reference, Trajectory):
            reference = DrakeJointReference(reference)
        elif not isinstance(reference, JointTrajectory):
            raise BadInputError(f"a joint reference must be a JointReference or a 1 x 1 "
                                f"Trajectory, got {_describe(reference)}")
        result.append(reference)
    if count is not None and len(result) != count:
        raise BadInputError(f"{len(result)} joint references given; the arm needs n - 1 = "
                            f"{count}")
    return result


def checked_flat_output(trajectory, joint_references, count: int,
                        duration: float) -> tuple[PoseTrajectory, list]:
    """The pose trajectory and the ``count`` (n - 1) joint references of a run over
    [0, duration], as the source uses them (as_pose_trajectory, as_joint_references),
    each validated and checked over the run (ValueError naming the cause)."""
    pose = as_pose_trajectory(trajectory)
    pose.validate()
    pose.check_run(duration)
    joints = as_joint_references(joint_references, count)
    for joint in joints:
        joint.validate()
        joint.check_run(duration)
    return pose, joints


class _Row(Trajectory):
    """Row r of a vector trajectory, as a 1 x 1 trajectory."""

    def __init__(self, trajectory, row: int):
        Trajectory.__init__(self)
        self._trajectory, self._row = trajectory, row

    def rows(self):
        return 1

    def cols(self):
        return 1

    def start_time(self):
        return self._trajectory.start_time()

    def end_time(self):
        return self._trajectory.end_time()

    def value(self, t):
        return np.asarray(self._trajectory.value(t))[self._row:self._row + 1]

    def EvalDerivative(self, t, k):
        return np.asarray(self._trajectory.EvalDerivative(t, k))[self._row:self._row + 1]

    def get_segment_times(self):
        return self._trajectory.get_segment_times()


def _row(trajectory, row: int):
    if isinstance(trajectory, PiecewisePolynomial):
        return trajectory.Block(row, 0, 1, 1)
    return _Row(trajectory, row)


def _check_quaternion_norm(rotation) -> None:
    breaks = (rotation.get_segment_times() if hasattr(rotation, "get_segment_times")
              else [rotation.start_time(), rotation.end_time()])
    for i in range(len(breaks) - 1):
        for t in np.linspace(breaks[i], breaks[i + 1], 33):
            norm = float(np.linalg.norm(np.asarray(rotation.value(t), float)))
            if not norm >= MIN_QUATERNION_NORM:
                raise BadInputError(
                    f"the quaternion trajectory's norm falls to {norm:.3g} at t={t:.6g} s "
                    f"(segment {i}): neighbouring knots should be signed alike (q . q' > 0)")


def _describe(value) -> str:
    if isinstance(value, Trajectory):
        return f"a {type(value).__name__} of shape {value.rows()} x {value.cols()}"
    return type(value).__name__


# ----- the scenario form ----------------------------------------------------------------
class _BuiltOnce:
    """A knots dataclass that keeps the Drake trajectories it builds (``_drake``, keyed by
    its fields) but pickles and copies without them (pydrake trajectories do not pickle)."""

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_drake", None)
        return state


@dataclass
class PoseKnots(_BuiltOnce):
    """End-effector pose knots (``!PoseKnots`` as a scenario's ``trajectory``), made into
    Drake trajectories (`DrakePoseTrajectory`).

    Position: with ``position_derivatives`` a Hermite spline of degree 2k + 1 (C^k) through
    the knots' values and derivatives 1..k; without them, Drake's cubic spline with
    continuous second derivatives, at rest at both ends (C^2). Attitude: with
    ``quaternion_derivatives`` a Hermite spline of the quaternion's components, normalized
    (C^k); without them Drake's PiecewiseQuaternionSlerp (C^0 where the rate changes).
    """
    # Knot times (s), strictly increasing.
    times: list[float] = field(default_factory=lambda: [0.0, 2.0])
    # End-effector positions p_WE (m), one per knot.
    positions: list[list[float]] = field(
        default_factory=lambda: [[0.0, 0.0, 0.0], [0.5, 0.0, 0.5]])
    # Optional: derivatives 1..k of the position at every knot, [knot][order - 1][xyz].
    position_derivatives: list[list[list[float]]] = field(default_factory=list)
    # End-effector attitudes, one per knot: roll-pitch-yaw (rad) or unit quaternions
    # (w, x, y, z); give one of the two.
    rpy: list[list[float]] = field(default_factory=list)
    quaternions: list[list[float]] = field(default_factory=list)
    # Optional: derivatives 1..k of the quaternion's components at every knot,
    # [knot][order - 1][wxyz] (needs `quaternions`).
    quaternion_derivatives: list[list[list[float]]] = field(default_factory=list)
    # The least continuity accepted at an interior knot, 0..4 (docs/design.md §11).
    min_continuity: int = DEFAULT_CONTINUITY
    # A YAML file holding the fields above (at most 1 MiB); when given, they are read from
    # it and the ones written here are ignored. A relative path given in a scenario file is
    # relative to that file's folder; in --scenario_text or from Python, to the working
    # folder.
    knots_file: str = ""

    def knots(self) -> "PoseKnots":
        """The knots this names: itself, or the contents of ``knots_file``, read strictly
        (drake_aerial.yaml_input, at most bounds.MAX_INPUT_BYTES); an error names the field
        and the line, never the file's contents."""
        if not self.knots_file:
            return self
        path = Path(self.knots_file)
        what = "trajectory.knots_file"
        if not path.is_file():
            raise BadInputError(f"{what}={self.knots_file!r} "
                                f"{'is not a regular file' if path.exists() else 'does not exist'}")
        source = f"{what} {self.knots_file}"
        text = yaml_input.read_text(path, what, quiet=True)
        node = yaml_input.parse(text, source, quiet=True)
        if node is None:
            raise BadInputError(f"{source}: empty (it must hold the knots' fields)")
        yaml_input.check_schema(node, PoseKnots, source, path="trajectory", quiet=True,
                                document_root=True)
        try:
            loaded = yaml_load_typed(schema=PoseKnots, data=text,
                                     defaults=PoseKnots())
        except Exception:  # noqa: BLE001 - the loader raises many types; its words quote
            raise BadInputError(f"{source}: not a !PoseKnots' knots") from None
        if loaded.knots_file:
            raise BadInputError(f"{what} {self.knots_file!r} names another knots_file")
        return loaded

    def validate(self) -> "PoseKnots":
        self.to_drake()
        return self

    def check_run(self, duration: float) -> None:
        self.to_drake().check_run(duration)

    def compiled_flat_output(self, joints: list):
        return self.to_drake().compiled_flat_output(joints)

    def to_drake(self) -> DrakePoseTrajectory:
        """The Drake trajectories of the knots, checked (BadInputError naming the field)."""
        cached = getattr(self, "_drake", None)
        key = tuple(repr(getattr(self, f.name)) for f in fields(self))
        if cached is not None and cached[0] == key:
            return cached[1]
        knots = self.knots()
        check_waypoint_count("trajectory.times", knots.times)
        times = np.asarray(knots.times, float)
        if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
            raise BadInputError(f"trajectory.times={knots.times!r} must be >= 2 strictly "
                                "increasing values")
        positions = _per_knot("trajectory.positions", knots.positions, times.size, 3)
        position = (hermite_spline(times, np.concatenate([
            positions[:, None], _derivatives("trajectory.position_derivatives",
                                             knots.position_derivatives, times.size, 3)], 1))
                    if knots.position_derivatives else
                    PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                        times, positions.T, np.zeros(3), np.zeros(3)))
        if bool(knots.rpy) == bool(knots.quaternions):
            raise BadInputError("trajectory: give the attitudes as one of rpy or quaternions")
        if knots.rpy:
            if knots.quaternion_derivatives:
                raise BadInputError("trajectory.quaternion_derivatives needs quaternions, "
                                    "not rpy")
            rotations = [RollPitchYaw(r).ToRotationMatrix()
                         for r in _per_knot("trajectory.rpy", knots.rpy, times.size, 3)]
            rotation = PiecewiseQuaternionSlerp(times.tolist(), rotations)
        else:
            q = _per_knot("trajectory.quaternions", knots.quaternions, times.size, 4)
            norms = np.linalg.norm(q, axis=1)
            if np.any(np.abs(norms - 1.0) > 1e-6):
                i = int(np.argmax(np.abs(norms - 1.0)))
                raise BadInputError(f"trajectory.quaternions[{i}] has norm {norms[i]:.6g}, "
                                    "not 1")
            if knots.quaternion_derivatives:
                rates = _derivatives("trajectory.quaternion_derivatives",
                                     knots.quaternion_derivatives, times.size, 4)
                rotation = hermite_spline(times, np.concatenate([q[:, None], rates], 1))
            else:
                rotation = PiecewiseQuaternionSlerp(
                    times.tolist(), [Quaternion(wxyz=x / np.linalg.norm(x)) for x in q])
        result = DrakePoseTrajectory(position, rotation,
                                     min_continuity=knots.min_continuity).validate()
        self._drake = (key, result)
        return result

    def pose(self, t: float, order: int = FLAT_ORDER) -> tuple[Jet, Jet]:
        return self.to_drake().pose(t, order)


@dataclass
class DrakeTrajectory(PoseKnots):
    """PoseKnots under its former name: scenario files with ``!DrakeTrajectory`` still
    load (and are written back as ``!PoseKnots``)."""


@dataclass
class JointKnots(_BuiltOnce):
    """A joint reference r_j,d(t) through knots (``!JointKnots`` among a scenario's
    ``joint_references``), as a Drake trajectory: with ``derivatives`` a Hermite spline of
    degree 2k + 1 (C^k), without them Drake's cubic spline at rest in velocity at both
    ends (C^2). Held outside its times."""
    # Knot times (s), strictly increasing.
    times: list[float] = field(default_factory=lambda: [0.0, 2.0])
    # The joint angle at each knot (rad).
    values: list[float] = field(default_factory=lambda: [0.0, 0.0])
    # Optional: derivatives 1..k of the angle at every knot, [knot][order - 1].
    derivatives: list[list[float]] = field(default_factory=list)
    # The least continuity accepted at an interior knot, 0..4 (docs/design.md §11).
    min_continuity: int = DEFAULT_CONTINUITY

    def to_drake(self) -> DrakeJointReference:
        key = repr((self.times, self.values, self.derivatives, self.min_continuity))
        cached = getattr(self, "_drake", None)
        if cached is not None and cached[0] == key:
            return cached[1]
        check_waypoint_count("joint knots times", self.times)
        times = np.asarray(self.times, float)
        if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
            raise BadInputError(f"joint knots times={self.times!r} must be >= 2 strictly "
                                "increasing values")
        values = _per_knot("joint knots values", np.reshape(self.values, (-1, 1)),
                           times.size, 1)
        if self.derivatives:
            rates = _derivatives("joint knots derivatives", self.derivatives, times.size, None)
            trajectory = hermite_spline(times, np.concatenate([values[:, None], rates], 1))
        else:
            trajectory = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                times, values.T, np.zeros(1), np.zeros(1))
        result = DrakeJointReference(trajectory, min_continuity=self.min_continuity)
        result.validate()
        self._drake = (key, result)
        return result

    def validate(self) -> "JointKnots":
        self.to_drake()
        return self

    def jet(self, t: float, order: int = FLAT_ORDER) -> Jet:
        return self.to_drake().jet(t, order)

    def compiled(self):
        return self.to_drake().compiled()

    def check_run(self, duration: float) -> None:
        self.to_drake().check_run(duration)


def _per_knot(name: str, value, count: int, size: int) -> np.ndarray:
    array = _array(value)
    if array.shape != (count, size) or not np.all(np.isfinite(array)):
        raise BadInputError(f"{name} must hold one finite {size}-vector per knot "
                            f"({count}), got shape {array.shape}")
    return array


def _derivatives(name: str, value, count: int, size: int | None) -> np.ndarray:
    """[knot][order - 1][component] (or [knot][order - 1] when ``size`` is None, a
    scalar), as an array (count, k, size or 1)."""
    array = _array(value)
    if size is None and array.ndim == 2:
        array, size = array[..., None], 1
    if (array.ndim != 3 or array.shape[0] != count or not 1 <= array.shape[1] <= FLAT_ORDER
            or array.shape[2] != size or not np.all(np.isfinite(array))):
        raise BadInputError(f"{name} must be [knot][order - 1][component]: one entry "
                            f"per knot ({count}), orders 1..k with k <= {FLAT_ORDER}, {size} "
                            f"finite components each; got shape {array.shape}")
    return array


def _array(value) -> np.ndarray:
    """Nested lists as a float array; ragged ones as an empty array of shape (0,)."""
    try:
        return np.asarray(value, float)
    except ValueError:
        return np.zeros(0)


__all__ = ["DEFAULT_CONTINUITY", "ContinuityError", "DrakePoseTrajectory",
           "DrakeJointReference", "PoseKnots", "DrakeTrajectory", "JointKnots",
           "hermite_spline", "knot_continuity", "as_pose_trajectory", "as_joint_references",
           "checked_flat_output"]
