"""The shape controller's tick compiled (numba) on flat float64 arrays: the desired
attitude (17)-(18) with its rates, the hybrid attitude error (22)-(26) and the shape law
(27) in r_f coordinates, in one call.

The functions mirror `shape.py`'s (`desired_attitude` with `limit_rates`,
`tangent_map` ~ `so3.lemma1_rate_gradient` and its rate, `shape_velocity_map`,
`shape_law`, `shape_tick` ~ `shape_evaluation`); `hybrid.py` and `so3.lemma1_decompose`
define the rest. `tests/test_kernels.py` checks them against those definitions. The
packed arguments are laid out in `control.layouts`.
"""

import math

import numpy as np
from numba import njit

from drake_aerial.control.layouts import (
    MEMORY_JOINT_INTEGRAL, MEMORY_PHI_BRANCH, MEMORY_Q_REFERENCE, SHAPE,
    pack_shape_diagnostics, shape_constants_layout, shape_diagnostics_size, shape_gains)
from drake_aerial.dynamics.decomposition_kernel import project
from drake_aerial.math.jet_kernels import cross, inner, matmul, matvec, to_coefficients
from drake_aerial.math.so3 import unit_perpendicular
from drake_aerial.math.so3_kernels import (
    exponential_coordinates, lemma1_angle, lifted_quaternion, rotation_from_quaternion)
from drake_aerial.model.geometry_kernels import com_and_jacobian
from drake_aerial.model.layouts import (
    BASE_POSITION, COMMAND_F0_Z1, COMMAND_F0_Z1PERP, COMMAND_TAU0, JOINT_POSITIONS,
    QUATERNION, SHAPE_JOINTS, command_size, split_state)
from drake_aerial.planning.flatness_kernels import base_attitude, base_force
from drake_aerial.planning.layouts import y2_blocks

_OPTIONS = {"cache": True, "nogil": True}
#: A body that compiled callers share: numba inlines it (its IR) in each, so that it is
#: not also compiled on its own (numba optimizes a callee's code for itself and again in
#: the module of each caller it is linked into). Called from Python, it compiles as any.
_INLINED = dict(_OPTIONS, inline="always")

#: Status codes of `shape_tick`: the law was computed, or which map was singular.
OK, THEOREM1_SINGULAR, LEMMA1_SINGULAR = 0, 1, 2


@njit(**_OPTIONS)
def _capped(vector, limit):
    """vector scaled down to norm ``limit`` when above it (shape.limit_rates)."""
    norm = math.sqrt(vector[0] ** 2 + vector[1] ** 2 + vector[2] ** 2)
    return vector if norm <= limit else vector * (limit / norm)


@njit(**_OPTIONS)
def desired_attitude(R0l_d, F_d, constants):
    """R0,d, omega0,d and its rate from the series of R0l,d and F_d (order 2) by eqs.
    (15)-(18), capped (shape.desired_attitude, shape.limit_rates); ``constants`` are
    `shape_constants`'. Returns (R0_d, w0_d, w0_d_dot, (<F0, z1>, <F0, z1_perp>), F0_B,
    margin_force)."""
    c = constants
    z1, z1_perp = c[SHAPE.z1: SHAPE.z1 + 3], c[SHAPE.z1_perp: SHAPE.z1_perp + 3]
    margin_min = c[SHAPE.force_margin_min]
    f_perp, along, F0_z1perp, F0_B, margin = base_force(
        R0l_d, F_d, z1, z1_perp, c[SHAPE.gravity_force: SHAPE.gravity_force + 3],
        margin_min)
    force = np.array([along[0], F0_z1perp[0]])
    if margin < margin_min:
        return np.eye(3), np.zeros(3), np.zeros(3), force, F0_B[0].copy(), margin
    R0, _, omega = base_attitude(R0l_d, f_perp, z1, z1_perp, 0.0, bool(0))  # not literal
    return (R0[0].copy(), _capped(omega[0].copy(), c[SHAPE.desired_rate_limit]),
            _capped(omega[1].copy(), c[SHAPE.desired_acceleration_limit]), force,
            F0_B[0].copy(), margin)


def shape_constants(config, parameters, gains, force_margin_min: float,
                    tilt_margin_min: float) -> np.ndarray:
    """The constants of `shape_tick` as one float64 array
    (`control.layouts.shape_constants_layout`: each array argument of a compiled call
    costs its dispatch about as much as the arithmetic of a map): the blocks named as
    ControllerConfig fields from ``config``, the gain matrices of eq. (27) from
    ``gains`` (control.shape.ShapeGains), the model's from ``parameters``."""
    perp_x = unit_perpendicular(parameters.z1)
    return shape_constants_layout(len(gains.k_i_r)).pack_from(
        config, k_gamma=gains.k_gamma, k_mu=gains.k_mu, k_i_r=gains.k_i_r,
        z1=parameters.z1, z1_perp=parameters.z1_perp, perp_x=perp_x,
        perp_y=np.cross(parameters.z1, perp_x),
        gravity_force=[0.0, 0.0, -parameters.total_mass * parameters.gravity],
        force_margin_min=force_margin_min, tilt_margin_min=tilt_margin_min)


@njit(**_OPTIONS)
def tangent_map(R0, w0, z1):
    """a(R0) with phi_dot = a^T w0 (the tangent map (10), so3.lemma1_rate_gradient) and
    its rate along R0_dot = R0 hat(w0) (so3.lemma1_rate_gradient_dot)."""
    u = matvec(R0.T, z1)
    denominator = 1.0 + inner(z1, u)
    u_dot = cross(u, w0)            # d/dt (R0^T z1) = -hat(w0) R0^T z1
    rate, squared = inner(z1, u_dot), denominator ** 2
    a = np.empty(3)
    a_dot = np.empty(3)
    for r in range(3):              # (z1 + u) / d and u_dot / d - (z1 + u) rate / d^2
        z1_u = z1[r] + u[r]
        a[r] = z1_u / denominator
        a_dot[r] = u_dot[r] / denominator - z1_u * rate / squared
    return a, a_dot


@njit(**_OPTIONS)
def shape_velocity_map(a, size):
    """(P, P^-1) with mu = P mu_f: rdot1 = r1a_dot - a^T w0 (shape.shape_velocity_map)."""
    P = np.eye(size)
    P_inv = np.eye(size)
    for r in range(3):
        P[SHAPE_JOINTS, r] = -a[r]
        P_inv[SHAPE_JOINTS, r] = a[r]
    return P, P_inv


@njit(**_OPTIONS)
def shape_law(R0, R_e, xi_e, phi, r, M, C_mu, S_E, mu, w0_d, w0_d_dot, r_f_d, F0_B,
              constants, joint_integral):
    """Eq. (27) corrected for mu = P mu_f (shape.shape_law) at the base attitude R0, the
    attitude error R_e = R0,d^T R0 with its exponential coordinates xi_e, phi and the
    joints r, the shape system's M, C(r, mu) mu, S_E and mu, the desired rates w0,d and
    its rate, r_f,d's derivatives 0..2 (3, n) and the commanded base force F0_B, with
    z1 and the gains of ``constants`` (`shape_constants`'); the joint integral acts
    where k_i_r > 0. Returns (tau0 and tau_r, gamma_e, omega_e, r_f)."""
    n = r.shape[0]
    size = mu.shape[0]
    k_gamma, k_mu, k_i_r = shape_gains(constants, n)
    z1 = constants[SHAPE.z1: SHAPE.z1 + 3]
    w0 = mu[:SHAPE_JOINTS].copy()
    a, a_dot = tangent_map(R0, w0, z1)
    P, P_inv = shape_velocity_map(a, size)
    mu_f = matvec(P_inv, mu)
    P_dot_mu_f = np.zeros(size)
    P_dot_mu_f[SHAPE_JOINTS] = -inner(a_dot, w0)
    r_f = r.copy()
    r_f[0] = r[0] + phi
    R_e_T_w0_d = matvec(R_e.T, w0_d)
    w_e = w0 - R_e_T_w0_d
    gamma_e = np.zeros(size)
    mu_f_e = np.zeros(size)
    feedforward_rate = np.zeros(size)       # w in mu_f_e_dot = mu_f_dot + w
    spin = cross(w0, R_e_T_w0_d)
    R_e_T_w0_d_dot = matvec(R_e.T, w0_d_dot)
    for e in range(3):
        gamma_e[e] = xi_e[e]
        mu_f_e[e] = w_e[e]
        feedforward_rate[e] = spin[e] - R_e_T_w0_d_dot[e]
    for j in range(n):
        gamma_e[SHAPE_JOINTS + j] = r_f[j] - r_f_d[0, j]
        mu_f_e[SHAPE_JOINTS + j] = mu_f[SHAPE_JOINTS + j] - r_f_d[1, j]
        feedforward_rate[SHAPE_JOINTS + j] = -r_f_d[2, j]
    M_f = matmul(matmul(P.T, M), P)
    # -k_gamma gamma_e - k_mu mu_f_e - M_f w, row by row (matvec's sums)
    feedback = np.empty(size)
    for e in range(size):
        feedback[e] = (-_row_times(k_gamma, e, gamma_e) - _row_times(k_mu, e, mu_f_e)
                       - _row_times(M_f, e, feedforward_rate))
    for j in range(n):
        if k_i_r[j] > 0.0:
            feedback[SHAPE_JOINTS + j] -= k_i_r[j] * joint_integral[j]
    # eq. (27), corrected: tau_E = P^-T feedback + M P_dot mu_f + C_mu; tau_E = S_E^T F0 + tau
    torques = np.empty(size)
    for e in range(size):
        torques[e] = ((_column_times(P_inv, e, feedback) + _row_times(M, e, P_dot_mu_f)
                       + C_mu[e]) - _column_times(S_E, e, F0_B))
    return torques, gamma_e, w_e, r_f


@njit(**_OPTIONS)
def _row_times(A, row, x):
    """(A x)[row], summed as `matvec` does."""
    s = 0.0
    for e in range(A.shape[1]):
        s += A[row, e] * x[e]
    return s


@njit(**_OPTIONS)
def _column_times(A, column, x):
    """(A^T x)[column], summed as `matvec` of A.T does."""
    s = 0.0
    for e in range(A.shape[0]):
        s += A[e, column] * x[e]
    return s


@njit(**_OPTIONS)
def _next_memory(memory, q_e, phi, gamma_e, constants, n, integrate):
    """The law's memory after a tick of an n-joint arm: q_e, phi and (when
    ``integrate``) the joint integral one control period on, clamped at
    |k_i_r integral| <= joint_integral_limit (of ``constants``)."""
    next_memory = memory.copy()
    next_memory[MEMORY_Q_REFERENCE: MEMORY_Q_REFERENCE + 4] = q_e
    next_memory[MEMORY_PHI_BRANCH] = phi
    if integrate:
        k_i_r = shape_gains(constants, n)[2]
        period, limit = constants[SHAPE.control_period], constants[SHAPE.joint_integral_limit]
        for j in range(k_i_r.shape[0]):
            bound = limit / (k_i_r[j] if k_i_r[j] > 0.0 else 1.0)
            value = memory[MEMORY_JOINT_INTEGRAL + j] + period * gamma_e[SHAPE_JOINTS + j]
            next_memory[MEMORY_JOINT_INTEGRAL + j] = min(max(value, -bound), bound)
    return next_memory


@njit(**_INLINED)
def shape_tick(x, y2, F_d, M_drake, bias, p_com_W, J_c, memory, integrate, constants):
    """One evaluation of the shape law at the plant state x = (q, v), the FlatnessInverse's
    y2 derivatives, the locked law's F_d derivatives (9,) and the plant terms of
    `DynamicsDecomposition.plant_terms_of_state`, with the law's memory
    (`control.layouts.shape_memory_layout`: q_ref, the branch of phi, the joint
    integral): q_ref is the stored quaternion that carries the hybrid branch; the joint
    integral acts where k_i_r > 0 and, when ``integrate``, moves on one period.
    ``constants`` are `shape_constants`'.

    Returns (status, margin, command, diagnostics, next_memory): status OK, or
    THEOREM1_SINGULAR / LEMMA1_SINGULAR with the offending margin; command =
    (<F0, z1>, <F0, z1_perp>, tau0, tau_r); diagnostics as ShapeController's
    shape_diagnostics port (`control.layouts.shape_diagnostics_layout`); next_memory as
    ``memory``."""
    _, R0l_t, r_f_t = y2_blocks(y2, split_state(x)[2])
    return shape_tick_at(x, R0l_t, r_f_t, F_d, M_drake, bias, p_com_W, J_c, memory,
                         integrate, constants)


@njit(**_INLINED)
def shape_tick_at(x, R0l_t, r_f_t, F_d, M_drake, bias, p_com_W, J_c, memory, integrate,
                  constants):
    """`shape_tick` with y2's blocks R0l and r_f (`y2_blocks`) given."""
    q, v, n = split_state(x)
    c = constants
    z1 = c[SHAPE.z1: SHAPE.z1 + 3]
    # ----- the desired attitude, eqs. (15)-(18), from R0l,d and F_d (order 2)
    R0l_d = to_coefficients(R0l_t[:3].copy())
    r_f_d = r_f_t[:3].copy()  # derivatives 0..2
    R0_d, w0_d, w0_d_dot, force, F0_B, margin_force = desired_attitude(
        R0l_d.reshape(3, 3, 3), to_coefficients(F_d.reshape(3, 3)), c)
    command = np.zeros(command_size(n))
    diagnostics = np.zeros(shape_diagnostics_size(n))
    if margin_force < c[SHAPE.force_margin_min]:
        return THEOREM1_SINGULAR, margin_force, command, diagnostics, memory
    # ----- the decomposition (2)-(3) and the actual phi (Lemma 1 of R0 about z1)
    R0 = rotation_from_quaternion(q[QUATERNION: QUATERNION + 4])
    _, S_E, M, C_mu, mu = project(R0, q[BASE_POSITION: BASE_POSITION + 3], v, M_drake,
                                  bias, p_com_W, J_c)
    tilt_margin_min = c[SHAPE.tilt_margin_min]
    phi, tilt = lemma1_angle(R0, z1, c[SHAPE.perp_x: SHAPE.perp_x + 3],
                             c[SHAPE.perp_y: SHAPE.perp_y + 3], memory[MEMORY_PHI_BRANCH],
                             tilt_margin_min)
    if tilt < tilt_margin_min:
        return LEMMA1_SINGULAR, tilt, command, diagnostics, memory
    # ----- the hybrid error (22)-(26): R_e = R0,d^T R0 as a lifted quaternion
    R_e = matmul(R0_d.T, R0)
    q_e = lifted_quaternion(R_e, memory[MEMORY_Q_REFERENCE: MEMORY_Q_REFERENCE + 4])
    xi_e = exponential_coordinates(q_e)
    # ----- eq. (27) in r_f coordinates, mu = P mu_f (shape.shape_law)
    r = q[JOINT_POSITIONS:]
    torques, gamma_e, w_e, r_f = shape_law(
        R0, R_e, xi_e, phi, r, M, C_mu, S_E, mu, w0_d, w0_d_dot, r_f_d, F0_B, c,
        memory[MEMORY_JOINT_INTEGRAL:])
    command[COMMAND_F0_Z1] = force[0]
    command[COMMAND_F0_Z1PERP] = force[1]
    command[COMMAND_TAU0:] = torques
    diagnostics = pack_shape_diagnostics(
        xi_e, 1.0 if q_e[0] < 0.0 else 0.0, margin_force,
        math.sqrt(w_e[0] ** 2 + w_e[1] ** 2 + w_e[2] ** 2), r_f, r_f_d[0])
    return OK, margin_force, command, diagnostics, _next_memory(
        memory, q_e, phi, gamma_e, c, n, integrate)


@njit(**_OPTIONS)
def shape_tick_on_model(x, y2, F_d, M_drake, bias, memory, integrate, constants, geometry):
    """`shape_tick` with the COM and its Jacobian from the model's geometry
    (`model.geometry_kernels.com_and_jacobian`, ``geometry`` its `geometry_constants`):
    only the mass matrix and the bias term come from MultibodyPlant."""
    p_com_W, J_c = com_and_jacobian(x, geometry)
    return shape_tick(x, y2, F_d, M_drake, bias, p_com_W, J_c, memory, integrate,
                      constants)
