"""The quadrotor platform's reference from the 6-D end-effector reference (pure math).

A base whose force is a thrust along one body axis t (z1_perp, the base's z) must tilt
that axis, b3 = R_B t, onto the direction of m p_c_ddot - m g (p_c: the system COM).
With every joint turning about one axis u of the base (joint 1's, perpendicular to t;
a joint's axis may be -u), the end-effector attitude the base allows is R_B
Rot_u(theta) R_LE, theta = s1 r1 + ... + sn rn (s_i = +-1 as joint i's axis is +-u, s1 =
1), R_LE the end-effector frame in the last link's; so R_L = R_E R_LE^T, the last link's
attitude, has R_L u = R_B u: of the desired attitude R_E,d the base can follow the
heading only, and the arm one angle. The reference is therefore

- b3 from the COM acceleration, the base's u axis the projection of R_L,d u onto the
  plane perpendicular to b3 (Lee et al.'s b1,d, built from the end effector's heading),
- theta maximising tr(Rot_u(theta)^T R_B^T R_L,d) (the nearest reachable attitude),
  r2..rn from the scenario's joint references and r1 = theta - (s2 r2 + ... + sn rn),
- the COM placed so that the end effector sits at p_E,d: p_c = p_E,d - R_B (a(r) - c(r)),
  a and c the end effector's and the COM's offsets from the base origin (base frame),
  the arm's forward kinematics of eq. (13) (planning.flatness.arm_geometry).

A joint out of that plane is held at its reference's value at t = 0 (``held_arm``,
quadrotor.held_joints): the arm above is then the planar one left with it locked, and r
holds every joint, the held ones constant.

b3 depends on p_c_ddot, which depends on R_B: the fixed point is found on jets by
``iterations`` substitutions, each costing two derivative orders (so the pose is taken
to order 2 + 2 (iterations + 1); the waypoint family is C^4 only, so its reference
jumps in Omega_d's rate at interior waypoints); the leftover angle between b3 and the direction its
last p_c asks for is returned as ``residual``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_aerial.math.jet import (
    Jet, atan2, cross, dot, hat, rotation_about_axis, sin_cos, sqrt, vee)
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.planning.flatness import arm_geometry
from drake_aerial.quadrotor.held_joints import HeldArm, hold_out_of_plane
from drake_aerial.validation import BadInputError

#: Tolerance (rad) on "every joint turns about the same axis u, perpendicular to the
#: base's x and z, and the thrust axis is the base's z" for a model given as numbers; a
#: model file's is its model_file.angle_tolerance (angles written to 4 decimals).
AXIS_TOLERANCE = 1e-9


@dataclass
class QuadrotorReferenceSample:
    """The reference at one time, each a jet of order 2 (value, rate, acceleration)."""
    t: float
    p_c: Jet          # system COM, world
    R_WB: Jet         # base attitude
    r: Jet            # joints r1..rn
    w_WB_B: np.ndarray       # base angular velocity Omega_d (base frame)
    w_dot_WB_B: np.ndarray   # its rate
    residual: float          # rad: angle between b3 and the direction p_c asks for


def check_planar_arm(parameters: AerialManipulatorParameters,
                     tolerance: float = AXIS_TOLERANCE) -> np.ndarray:
    """The common joint axis u (joint 1's); one-line BadInputError unless, within
    ``tolerance``, every joint turns about it or -u (a planar arm), z1_perp (the thrust
    axis) is the base's z and u is perpendicular to the base's x and z. The arm's
    geometry is free (ArmGeometry)."""
    axes = parameters.axes()
    u = axes[0]
    for i, axis in enumerate(axes[1:], start=2):
        if min(np.linalg.norm(axis - u), np.linalg.norm(axis + u)) > tolerance:
            raise BadInputError(
                f"the quadrotor baseline needs a planar arm, every joint about joint 1's "
                f"axis {_fmt(u)} or against it (within {tolerance:g}): joint {i}'s axis is "
                f"{_fmt(axis)}")
    t = np.asarray(parameters.z1_perp, float)
    if np.linalg.norm(t - [0.0, 0.0, 1.0]) > tolerance:
        raise BadInputError(f"the quadrotor baseline needs z1_perp {_fmt(t)} to be the "
                            f"base's z axis, its thrust axis (within {tolerance:g})")
    if abs(u[2]) > tolerance or abs(u[0]) > tolerance:
        raise BadInputError(f"the quadrotor baseline needs joint 1's axis {_fmt(u)} "
                            f"perpendicular to the base's x and z (thrust) axes (within "
                            f"{tolerance:g})")
    return u


def held_arm(parameters: AerialManipulatorParameters, joint_references,
             tolerance: float = AXIS_TOLERANCE) -> HeldArm:
    """The planar arm the baseline flies (quadrotor.held_joints): every joint out of
    joint 1's plane held at its reference's value at t = 0 (``joint_references``: joints
    2..n's)."""
    return hold_out_of_plane(parameters, [0.0] + [
        float(np.asarray(j.jet(0.0, 0).value)) for j in joint_references], tolerance)


def held_note(arm: HeldArm, joint_names=()) -> str | None:
    """One line naming the joints ``arm`` holds, their angles and axes; None if none."""
    if not arm.held:
        return None
    names = list(joint_names)

    def named(joint) -> str:
        name = f" ({names[joint.index]})" if joint.index < len(names) else ""
        return (f"joint {joint.index + 1}{name} at {joint.angle:.6g} rad (axis "
                f"{_fmt(joint.axis)})")
    held = ", ".join(named(joint) for joint in arm.held)
    each, it = ("each ", "each is") if len(arm.held) > 1 else ("", "it is")
    return (f"the quadrotor baseline holds {held}, {each}at its reference at t = 0: out of "
            f"the arm's plane (joint 1's axis {_fmt(arm.parameters.axes()[0])}), {it} "
            f"locked in the baseline's reference and kept in the plant, held there by the "
            f"baseline's joint law")


def joint_signs(parameters: AerialManipulatorParameters) -> np.ndarray:
    """s_i = +-1: joint i's axis along joint 1's axis u or against it (a planar arm)."""
    u = parameters.axes()[0]
    return np.array([1.0 if float(axis @ u) > 0.0 else -1.0 for axis in parameters.axes()])


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x + 0.0:.6g}" for x in np.asarray(v, float)) + ")"


def _normalized(v: Jet) -> Jet:
    return v * sqrt(dot(v, v)).reciprocal()


def _columns(*vectors: Jet) -> Jet:
    order = min(v.order for v in vectors)
    return Jet(np.stack([v.c[: order + 1] for v in vectors], axis=-1))


def thrust_basis(u: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The base frame's (u, t x u, t) as columns: R_B = (R_B u, R_B t x R_B u, R_B t)
    times its transpose (u is perpendicular to t: z1 and z1_perp)."""
    return np.column_stack([u, np.cross(t, u), t])


class ArmGeometry:
    """Offsets of the end effector and of the system COM from the base origin, in the
    base frame, as functions of the joints (all about +-u), and the axes the base turns
    them by: u (joint 1's), the thrust axis t (z1_perp), R_LE and the joints' signs."""

    def __init__(self, parameters: AerialManipulatorParameters,
                 tolerance: float = AXIS_TOLERANCE):
        self.u = check_planar_arm(parameters, tolerance)
        self.signs = joint_signs(parameters)
        self.t = np.asarray(parameters.z1_perp, float)
        self.R_LE = parameters.end_effector_rotation()
        self.aligned_end_effector = not any(float(x) != 0.0
                                            for x in parameters.end_effector_rpy)
        self._parameters = parameters
        # The generated geometry with every axis exactly u, perpendicular to x: the
        # closed form Rot_u(theta) x = cos x + sin (u x x) along each link (exact there).
        self._closed_form = parameters.is_generated() and all(
            np.array_equal(axis, self.u) for axis in parameters.axes()) and (
            self.u[0] == 0.0)
        self.lengths = np.array([link.length for link in parameters.links])
        self.masses = np.array([link.mass for link in parameters.links])
        self.total_mass = parameters.total_mass
        x = np.array([1.0, 0.0, 0.0])
        self._x, self._ux = x, np.cross(self.u, x)

    def offsets(self, r: Jet) -> tuple[Jet, Jet]:
        """(a, c): end effector and COM positions relative to the base origin: link 1's
        frame turned by Rot_z1(r1) from the base's, the arm in it as eq. (13) places it
        (planning.flatness.arm_geometry: every link frame, joint offset and COM)."""
        if self._closed_form:
            return self._closed_form_offsets(r)
        arm = arm_geometry(self._parameters, Jet(r.c[:, 1:]))
        R1 = rotation_about_axis(self._parameters.z1, r[0])
        return R1 @ arm.p_ee, R1 @ arm.p_com

    def _closed_form_offsets(self, r: Jet) -> tuple[Jet, Jet]:
        joint = Jet.constant(np.zeros(3), r.order)
        com = Jet.constant(np.zeros(3), r.order)
        theta = None
        for k in range(len(self.lengths)):
            theta = r[k] if theta is None else theta + r[k]
            s, c = sin_cos(theta)
            direction = Jet(c.c[:, None] * self._x + s.c[:, None] * self._ux)
            com = com + (self.masses[k] / self.total_mass) * (
                joint + direction * (0.5 * self.lengths[k]))
            joint = joint + direction * self.lengths[k]
        return joint, com

    def last_link_attitude(self, R_E):
        """R_L = R_E R_LE^T (array or jet): the last link's attitude of an end-effector
        attitude; R_E itself for an end-effector frame aligned with the last link."""
        return R_E if self.aligned_end_effector else R_E @ self.R_LE.T


def base_attitude(b3: Jet, R_L: Jet, u: np.ndarray, t: np.ndarray) -> Jet:
    """R_B with R_B t = b3 and R_B u the projection of R_L u onto the plane normal to b3
    (R_L: the last link's attitude)."""
    u_L = R_L @ u
    w = _normalized(u_L - b3 * dot(u_L, b3))
    return _columns(w, cross(b3, w), b3) @ thrust_basis(u, t).T


def reachable_angle(R_B: Jet, R_L: Jet, u: np.ndarray, value=None) -> Jet:
    """theta maximising tr(Rot_u(theta)^T R_B^T R_L) (R_L: the last link's attitude):
    Rot_u = cos (I - u u^T) + sin hat(u) + u u^T, so the trace is cos(theta) c +
    sin(theta) s + const."""
    M = R_B.T @ R_L
    K = hat(u)
    P = np.eye(3) - np.outer(u, u)
    s = (M * K).sum(-1).sum(-1)
    c = (M * P).sum(-1).sum(-1)
    return atan2(s, c, value=value)


class QuadrotorReference:
    """The reference of the module docstring along a pose trajectory."""

    def __init__(self, *, parameters: AerialManipulatorParameters, pose_trajectory,
                 joint_references, iterations: int = 2, initial_theta: float | None = None,
                 axis_tolerance: float = AXIS_TOLERANCE):
        """``initial_theta`` (the sum of s_i r_i over the flown joints at the start) picks
        theta's branch at the first evaluation, as the paper platform's references start
        nearest the actual configuration; theta then follows itself continuously.
        ``axis_tolerance``: check_planar_arm's. A joint out of the arm's plane is held at
        its reference's value at t = 0 (quadrotor.held_joints; ``held``): the geometry is
        the planar arm left, and r holds every joint, the held ones constant."""
        joint_references = list(joint_references)
        self.held = held_arm(parameters, joint_references, axis_tolerance)
        self.arm = ArmGeometry(self.held.parameters, axis_tolerance)
        self._pose = pose_trajectory
        self._joints = [joint_references[k - 1] for k in self.held.flown[1:]]
        self._g = np.array([0.0, 0.0, -parameters.gravity])
        self.iterations = int(iterations)
        self.order = 2 + 2 * (self.iterations + 1)
        self._theta = initial_theta  # the branch of theta, followed continuously

    def _rest(self, t: float, order: int) -> Jet:
        return Jet(np.stack([j.jet(t, order).c for j in self._joints], axis=-1)) \
            if self._joints else Jet(np.zeros((order + 1, 0)))

    def _pose_at(self, b3: Jet, R_L: Jet, p_E: Jet, rest: Jet):
        u = self.arm.u
        R_B = base_attitude(b3, R_L, u, self.arm.t)
        theta = reachable_angle(R_B, R_L, u, value=self._near(R_B, R_L))
        rest = Jet(rest.c[: theta.order + 1])
        first = theta - (rest * self.arm.signs[1:]).sum(-1) if rest.shape[0] else theta
        r = Jet(np.concatenate([first.c[:, None], rest.c], axis=1))
        a, c = self.arm.offsets(r)
        p_c = p_E - R_B @ (a - c)
        return R_B, r, p_c

    def _near(self, R_B: Jet, R_L: Jet):
        theta = float(reachable_angle(Jet(R_B.c[:1]), Jet(R_L.c[:1]), self.arm.u).value)
        if self._theta is not None:
            theta += 2 * np.pi * np.round((self._theta - theta) / (2 * np.pi))
        return theta

    def evaluate(self, t: float) -> QuadrotorReferenceSample:
        R_E, p_E = self._pose.pose(t, self.order)
        R_L = self.arm.last_link_attitude(R_E)
        rest = self._rest(t, self.order)
        p_c = p_E   # the first guess: the COM accelerates as the end effector
        for _ in range(self.iterations + 1):
            b3 = _normalized(p_c.differentiate().differentiate() - self._g)
            R_B, r, p_c = self._pose_at(b3, R_L, p_E, rest)
        b3_wanted = _normalized(p_c.differentiate().differentiate() - self._g).value
        residual = float(np.arccos(np.clip(b3_wanted @ b3.value, -1.0, 1.0)))
        self._theta = float(np.sum(self.arm.signs * r.value))
        if self.held.held:
            r = Jet(self.held.all_joints(r.c))
        W = R_B.T @ R_B.differentiate()     # hat(Omega), order 1
        omega = vee(W)
        return QuadrotorReferenceSample(
            t=t, p_c=p_c.truncate(2), R_WB=R_B.truncate(2), r=r.truncate(2),
            w_WB_B=omega.value.copy(), w_dot_WB_B=omega.derivative_value(1).copy(),
            residual=residual)
