"""Proposition 1 and Theorem 1 (eqs. (11)-(19)) compiled (numba) on flat float64 arrays.

The readable definitions are the jet functions of `flatness.py`; these kernels compute
the same series in compiled loops, one call per map, for the FlatnessInverse's tick and
the controllers' desired attitude. `tests/test_kernels.py` checks each against its
readable version. Series are Taylor coefficients c[k] = x^(k) / k!; ports carry
derivatives.
"""

import math

import numpy as np
from numba import njit

from drake_aerial.math.jet_kernels import (
    atan2_series, cauchy_dot, cauchy_matvec, cauchy_matvec_transposed, cross,
    rotation_about_axis, rotation_product_into, square_root, to_coefficients,
    to_derivatives, transposed_product_entry)
from drake_aerial.math.so3_kernels import lemma1_parts, nearest_branch
from drake_aerial.model.geometry_kernels import arm_series
from drake_aerial.model.layouts import unpack_geometry
from drake_aerial.planning.layouts import DERIVATIVE_COUNT, pack_y2, y1_blocks, y2_blocks
from drake_aerial.planning.trajectory_kernels import screw_flat_output_packed

_OPTIONS = {"cache": True, "nogil": True}
#: A body that compiled callers share: numba inlines it (its IR) in each, so that it is
#: not also compiled on its own (numba optimizes a callee's code for itself and again in
#: the module of each caller it is linked into). Called from Python, it compiles as any.
_INLINED = dict(_OPTIONS, inline="always")


@njit(**_OPTIONS)
def proposition1(R_t, p_t, r_rest, constants, r1a_branch, rest_offsets):
    """Proposition 1 (flatness.flat_output_to_y2) from the derivatives of y1: R_t
    (K, 3, 3), p_t (K, 3), r_rest (K, n - 1), with the model's constants
    (`model.geometry_kernels.geometry_constants`). Returns
    (y2, p_WB, R1, margin_tilt): y2 the derivatives [p (K x 3), R0l (K x 9),
    r_f = (r1a, r2..rn) (K x n)] flattened (the FlatnessInverse's port), p_WB the base
    origin's series (K, 3), R1 link 1's attitude series; r1a on the branch nearest
    r1a_branch. When margin_tilt is below the constants' margin (Lemma 1 singular) the
    series are zero. ``rest_offsets`` (n - 1, multiples of 2 pi) are added to the values
    of r2..rn in r_f (flatness.shifted: only the nonzero ones)."""
    return _proposition1(R_t, p_t, r_rest, constants, r1a_branch, rest_offsets,
                         R_t.shape[0])


#: The derivatives of R0l and r1a that the laws and Theorem 1 read: 0..2 (the desired
#: attitude with its rate and acceleration).
LAWS_ROTATION_COUNT = 3


@njit(**_INLINED)
def proposition1_for_laws(y1, constants, r1a_branch, rest_offsets, out):
    """`proposition1` on the packed y1 (`y1_layout`, the FlatOutputTrajectorySource's
    port) for the fused controller's tick: y2 written into ``out`` (a work array of y2's
    size; each array a compiled call returns costs its dispatch about as much as a small
    map), the tilt margin returned, with R0l and r1a only to the order that the locked
    and the shape law and Theorem 1 read (derivatives 0..LAWS_ROTATION_COUNT - 1, zeros
    above): Lemma 1's series to that order. Each coefficient of a series is a sum over
    the lower ones only, so those computed are `proposition1`'s to the bit; p and
    r2..rn are whole."""
    R_t, p_t, r_rest = y1_blocks(y1, rest_offsets.shape[0] + 1)
    y2, _, _, margin = _proposition1(
        R_t, p_t, r_rest, constants, r1a_branch, rest_offsets,
        min(LAWS_ROTATION_COUNT, R_t.shape[0]))
    if out.shape[0] != y2.shape[0]:
        raise ValueError("proposition1_for_laws: out is not the size of y2")
    for e in range(y2.shape[0]):
        out[e] = y2[e]
    return margin


@njit(**_INLINED)
def reference_for_laws(y1, constants, r1a_branch, rest_offsets, out, branch_tick,
                       tilt_margin_min, total_mass, z1, z1_perp, gravity_force, phi_branch,
                       force_margin_min):
    """A tick's reference in one call: `proposition1_for_laws` (y2 into ``out``) and, on
    a ``branch_tick`` whose tilt margin is not below ``tilt_margin_min``, `theorem1` on
    that y2 (the flatness inverse's branch update: phi on the branch nearest
    ``phi_branch``). Returns (the tilt margin, Theorem 1's force margin, phi), the last
    two ``force_margin_min`` and ``phi_branch`` when Theorem 1 is not evaluated."""
    tilt = proposition1_for_laws(y1, constants, r1a_branch, rest_offsets, out)
    if not branch_tick or tilt < tilt_margin_min:
        return tilt, force_margin_min, phi_branch
    result = theorem1(out, rest_offsets.shape[0] + 1, total_mass, z1, z1_perp,
                      gravity_force, phi_branch, force_margin_min)
    return tilt, result[-1], result[1][0]


@njit(**_OPTIONS)
def screw_reference_for_laws(t, screw, joints, constants, r1a_branch, rest_offsets, out,
                             branch_tick, tilt_margin_min, total_mass, z1, z1_perp,
                             gravity_force, phi_branch, force_margin_min):
    """`reference_for_laws` on the screw's flat output at t
    (`trajectory_kernels.screw_flat_output_packed`, derivatives 0..FLAT_ORDER): the
    flat output, Proposition 1 and the branch update of a tick in one call."""
    return reference_for_laws(
        screw_flat_output_packed(t, screw, joints, DERIVATIVE_COUNT), constants, r1a_branch,
        rest_offsets, out, branch_tick, tilt_margin_min, total_mass, z1, z1_perp,
        gravity_force, phi_branch, force_margin_min)


@njit(**_INLINED)
def _proposition1(R_t, p_t, r_rest, constants, r1a_branch, rest_offsets, rotation_count):
    """`proposition1` with Lemma 1 (R0l and r1a) on the coefficients 0..rotation_count - 1
    of R1 (zeros above in y2)."""
    count = R_t.shape[0]
    n = r_rest.shape[1] + 1     # r_rest holds r2..rn
    _, _, _, _, R_LE, _, z1, x, y, margin_min = unpack_geometry(constants, n)
    R_c = to_coefficients(R_t.reshape(count, 9)).reshape(count, 3, 3)
    p_c = to_coefficients(p_t)
    r_c = to_coefficients(r_rest)
    Q, p_ee, p_com = arm_series(r_c, constants)
    QE_T = np.empty((count, 3, 3))                 # (Q_n R_LE)^T
    for k in range(count):
        for r in range(3):
            for t in range(3):
                QE_T[k, t, r] = (Q[k, r, 0] * R_LE[0, t] + Q[k, r, 1] * R_LE[1, t]
                                 + Q[k, r, 2] * R_LE[2, t])
    R1 = np.empty((count, 3, 3))
    rotation_product_into(R_c, QE_T, R1)           # eq. (12) solved for R1
    R0l, sin_theta, cos_theta, margin = lemma1_parts(R1[:rotation_count], z1, x, y,
                                                     margin_min)
    p_WB = np.zeros((count, 3))
    if margin < margin_min:
        return pack_y2(p_WB, np.zeros((count, 9)), np.zeros((count, n))), p_WB, R1, margin
    theta0 = nearest_branch(math.atan2(sin_theta[0], cos_theta[0]), r1a_branch)
    r1a = atan2_series(sin_theta, cos_theta, theta0)
    p_WB = p_c - cauchy_matvec(R1, p_ee)           # eq. (13) solved for joint 1
    p = p_WB + cauchy_matvec(R1, p_com)
    r_f = np.zeros((count, n))
    for k in range(count):
        if k < rotation_count:
            r_f[k, 0] = r1a[k]
        for j in range(1, n):
            r_f[k, j] = r_c[k, j - 1]
    for j in range(1, n):
        if rest_offsets[j - 1] != 0.0:
            r_f[0, j] = r_f[0, j] + rest_offsets[j - 1]
    R0l_rows = np.zeros((count, 9))
    R0l_rows[:rotation_count] = R0l.reshape(rotation_count, 9)
    y2 = pack_y2(to_derivatives(p), to_derivatives(R0l_rows), to_derivatives(r_f))
    return y2, p_WB, R1, margin


@njit(**_OPTIONS)
def base_force(R0l, F_d, z1, z1_perp, gravity_force, margin_min):
    """Eqs. (15)-(16) on series (flatness.base_force): f = R0l^T (F_d - m g),
    <F0, z1> = <f, z1>, f_perp = f - <f, z1> z1, <F0, z1_perp> = |f_perp| and
    F0 = <F0, z1> z1 + |f_perp| z1_perp.

    Returns (f_perp, F0_z1, F0_z1perp, F0_B, margin) with margin = |f_perp(0)| / |f(0)|;
    when margin < margin_min (Theorem 1 singular) the last three series are zero."""
    count = min(R0l.shape[0], F_d.shape[0])
    h = F_d[:count].copy()
    for r in range(3):
        h[0, r] -= gravity_force[r]
    f = cauchy_matvec_transposed(R0l, h)
    along = np.zeros(count)
    f_perp = np.zeros((count, 3))
    for k in range(count):
        along[k] = f[k, 0] * z1[0] + f[k, 1] * z1[1] + f[k, 2] * z1[2]
        for r in range(3):
            f_perp[k, r] = f[k, r] - along[k] * z1[r]
    norm_f = math.sqrt(f[0, 0] ** 2 + f[0, 1] ** 2 + f[0, 2] ** 2)
    perp = math.sqrt(f_perp[0, 0] ** 2 + f_perp[0, 1] ** 2 + f_perp[0, 2] ** 2)
    margin = perp / norm_f if norm_f > 0.0 else 0.0
    F0_z1perp = np.zeros(count)
    F0_B = np.zeros((count, 3))
    if margin < margin_min:
        return f_perp, along, F0_z1perp, F0_B, margin
    F0_z1perp = square_root(cauchy_dot(f_perp, f_perp))
    for k in range(count):
        for r in range(3):
            F0_B[k, r] = along[k] * z1[r] + F0_z1perp[k] * z1_perp[r]
    return f_perp, along, F0_z1perp, F0_B, margin


@njit(**_OPTIONS)
def base_attitude(R0l, f_perp, z1, z1_perp, phi_branch, has_branch):
    """Eqs. (17)-(18) on series (flatness.base_attitude_from_force): phi = atan2(<z1,
    z1_perp x f_perp>, <z1_perp, f_perp>) (on the branch nearest phi_branch when
    has_branch), R0 = R0l exp(phi hat(z1)) and the body rate omega0 = vee(R0^T R0_dot).
    Returns (R0, phi, omega0), omega0 one order lower."""
    count = min(R0l.shape[0], f_perp.shape[0])
    # <z1, z1_perp x f> = <f, z1 x z1_perp>
    normal = cross(z1, z1_perp)
    sine = np.zeros(count)
    cosine = np.zeros(count)
    for k in range(count):
        for r in range(3):
            sine[k] += f_perp[k, r] * normal[r]
            cosine[k] += f_perp[k, r] * z1_perp[r]
    phi0 = math.atan2(sine[0], cosine[0])
    if has_branch:
        phi0 = nearest_branch(phi0, phi_branch)
    phi = atan2_series(sine, cosine, phi0)
    R0 = rotation_about_axis(z1, phi)
    rotation_product_into(R0l[:count], R0.copy(), R0)
    omega = np.zeros((max(count - 1, 0), 3))
    if count > 1:
        R0_dot = np.empty((count - 1, 3, 3))
        for k in range(count - 1):
            for r in range(3):
                for t in range(3):
                    R0_dot[k, r, t] = R0[k + 1, r, t] * (k + 1.0)
        W = R0[:count - 1]  # vee of the antisymmetric part of W^T R0_dot, W = R0
        for k in range(count - 1):
            for e in range(3):  # omega[e]: the entries (e + 2, e + 1) less (e + 1, e + 2),
                r, t = (e + 2) % 3, (e + 1) % 3  # run-time indices (one compiled entry)
                omega[k, e] = 0.5 * (transposed_product_entry(W, R0_dot, k, r, t)
                                     - transposed_product_entry(W, R0_dot, k, t, r))
    return R0, phi, omega


@njit(**_OPTIONS)
def theorem1(y2, n, m, z1, z1_perp, gravity_force, phi_branch, margin_min):
    """Theorem 1 (flatness.reference_from_y2, eqs. (14)-(19)) from Proposition 1's y2
    derivatives (the layout of `proposition1`): F_d = m p_ddot, the base force and
    attitude on the branch nearest phi_branch, r1 = r1a - phi. Returns (R0, phi, omega0,
    F0_z1, F0_z1perp, F0_B, r (3, n), margin_force), all series of order 2 (omega0: 1);
    when margin_force < margin_min (singular) the series are zero."""
    p_t, R0l_t, r_f_t = y2_blocks(y2, n)
    p, R0l, r_f = to_coefficients(p_t), to_coefficients(R0l_t), to_coefficients(r_f_t)
    F_d = np.zeros((3, 3))               # eq. (14): F_d = m p_ddot, to order 2
    for k in range(3):
        for r in range(3):
            F_d[k, r] = m * p[k + 2, r] * (k + 1) * (k + 2)
    R0l_2 = R0l[:3].copy().reshape(3, 3, 3)
    f_perp, along, F0_z1perp, F0_B, margin = base_force(
        R0l_2, F_d, z1, z1_perp, gravity_force, margin_min)
    r = np.zeros((3, n))
    if margin < margin_min:
        return (np.zeros((3, 3, 3)), np.zeros(3), np.zeros((2, 3)), along, F0_z1perp,
                F0_B, r, margin)
    # bool(): a run-time flag, not a literal (one compiled base_attitude for both callers)
    R0, phi, omega = base_attitude(R0l_2, f_perp, z1, z1_perp, phi_branch, bool(1))
    for k in range(3):
        r[k, 0] = r_f[k, 0] - phi[k]      # eq. (19)
        for j in range(1, n):
            r[k, j] = r_f[k, j]
    return R0, phi, omega, along, F0_z1perp, F0_B, r, margin
