"""The arm's geometry compiled (numba) on flat float64 arrays: the link attitudes, the end
effector and the system COM of eqs. (12)-(13) on series, and the COM with its velocity
and its joint Jacobian at a plant state, from the model's constants
(`model.layouts.geometry_layout`). Used by Proposition 1 and by the three controllers.

The readable definition is `planning.flatness.arm_geometry`; `tests/test_kernels.py`
checks these kernels against it and against MultibodyPlant.
"""

import numpy as np
from numba import njit

from drake_aerial.math.jet_kernels import (
    cross, rotation_about_axis, rotation_about_axis_into, rotation_product_into)
from drake_aerial.math.so3_kernels import rotation_from_quaternion
from drake_aerial.model.layouts import (
    ANGULAR_VELOCITY, BASE_POSITION, GEOMETRY_TOTAL_MASS, GEOMETRY_Z1, JOINT_POSITIONS,
    JOINT_RATES, LINEAR_VELOCITY, QUATERNION, geometry_layout, geometry_links, joint_count,
    split_state)

_OPTIONS = {"cache": True, "nogil": True}


def geometry_constants(parameters, margin_min) -> np.ndarray:
    """The model's constants of these kernels and of Proposition 1, as one float64 array
    (`geometry_layout`): z1 and a fixed orthonormal pair x, y perpendicular to it
    (so3.unit_perpendicular), the singularity margin, the end-effector frame's attitude in
    the last link's frame, the links."""
    from drake_aerial.math.so3 import unit_perpendicular  # (plain Python)
    links = parameters.links
    z1 = np.asarray(parameters.z1, float)
    x = unit_perpendicular(z1)
    return geometry_layout(parameters.n).pack(
        total_mass=parameters.total_mass, z1=z1, x=x, y=np.cross(z1, x),
        margin_min=margin_min, R_LE=parameters.end_effector_rotation(),
        axes=[link.joint_axis for link in links], offsets=[link.offset() for link in links],
        coms=[link.com_position() for link in links], masses=[link.mass for link in links])


def arm_geometry(r_rest, axes, offsets, coms, masses, total_mass):
    """Eq. (12) and the positions behind eq. (13) on series (flatness.arm_geometry):
    Q_i = Q_{i-1} exp(r_i hat(axis_i)) (link i relative to link 1), the end effector
    and the system COM from joint 1, for r2..rn as series r_rest (K, n - 1) and n links
    (axes (n, 3), offsets and COMs (n, 3) in the links' frames, masses). Returns
    (Q_n (K, 3, 3), p_ee (K, 3), p_com (K, 3)): `arm_series` on those links, packed in
    plain Python (no command calls it: a kernel of its own would stay uncompiled)."""
    axes, offsets, coms = (np.asarray(a, float) for a in (axes, offsets, coms))
    axes_start, offsets_start, coms_start, masses_start, size = geometry_links(
        axes.shape[0])
    constants = np.zeros(size)
    constants[GEOMETRY_TOTAL_MASS] = total_mass
    constants[axes_start: offsets_start] = axes.ravel()
    constants[offsets_start: coms_start] = offsets.ravel()
    constants[coms_start: masses_start] = coms.ravel()
    constants[masses_start: size] = masses
    return arm_series(r_rest, constants)


@njit(**_OPTIONS)
def arm_series(r_rest, constants):
    """`arm_geometry` with the links of the model's `geometry_constants` (n - 1 the
    columns of r_rest), read in place; the links' products on work buffers."""
    count = r_rest.shape[0]
    n = r_rest.shape[1] + 1
    axes, offsets, coms, masses, _ = geometry_links(n)
    c = constants
    Q = np.zeros((count, 3, 3))
    for r in range(3):
        Q[0, r, r] = 1.0
    product = np.empty((count, 3, 3))
    rotation = np.empty((count, 3, 3))
    angle = np.empty(count)
    joint = np.zeros((count, 3))
    weighted = np.zeros((count, 3))
    for i in range(n):
        if i > 0:
            for k in range(count):
                angle[k] = r_rest[k, i - 1]
            a = axes + 3 * i
            rotation_about_axis_into(c[a], c[a + 1], c[a + 2], angle, rotation)
            rotation_product_into(Q, rotation, product)
            Q, product = product, Q
        com, offset, mass = coms + 3 * i, offsets + 3 * i, c[masses + i]
        for k in range(count):
            for r in range(3):
                # Q_i com_i is the link's COM and Q_i offset_i its tip, from its joint.
                position = (Q[k, r, 0] * c[com] + Q[k, r, 1] * c[com + 1]
                            + Q[k, r, 2] * c[com + 2])
                weighted[k, r] += mass * (joint[k, r] + position)
        for k in range(count):
            for r in range(3):
                joint[k, r] += (Q[k, r, 0] * c[offset] + Q[k, r, 1] * c[offset + 1]
                                + Q[k, r, 2] * c[offset + 2])
    total_mass = c[GEOMETRY_TOTAL_MASS]
    for k in range(count):
        for r in range(3):
            weighted[k, r] = weighted[k, r] / total_mass
    return Q, joint, weighted


@njit(**_OPTIONS)
def com_state(x, constants):
    """The system COM and its velocity in the world at the plant state x = (q, v) (Drake's
    layout: base quaternion, base origin, joints; w_WB_W, v_WB_W, joint rates), from the
    arm geometry of eq. (13) with `geometry_constants`: p = p_WB + R1 p_com(r2..rn),
    R1 = R_WB exp(r1 hat(z1)) (the base COM is at joint 1). Checked against
    MultibodyPlant in tests/test_kernels.py."""
    q, v, n = split_state(x)
    R_WB = rotation_from_quaternion(q[QUATERNION: QUATERNION + 4])
    r_rest = np.zeros((2, n - 1))   # the series of r2..rn to order 1
    for j in range(n - 1):
        r_rest[0, j] = q[JOINT_POSITIONS + 1 + j]
        r_rest[1, j] = v[JOINT_RATES + 1 + j]
    p_com = arm_series(r_rest, constants)[2]
    R_W = np.empty((2, 3, 3))       # R_WB and its rate hat(w_WB_W) R_WB
    w0, w1, w2 = v[ANGULAR_VELOCITY], v[ANGULAR_VELOCITY + 1], v[ANGULAR_VELOCITY + 2]
    for t in range(3):
        b0, b1, b2 = R_WB[0, t], R_WB[1, t], R_WB[2, t]     # w x (column t), as `cross`
        R_W[1, 0, t] = w1 * b2 - w2 * b1
        R_W[1, 1, t] = w2 * b0 - w0 * b2
        R_W[1, 2, t] = w0 * b1 - w1 * b0
        for r in range(3):
            R_W[0, r, t] = R_WB[r, t]
    angle = np.array([q[JOINT_POSITIONS], v[JOINT_RATES]])
    R1 = np.empty((2, 3, 3))
    rotation_about_axis_into(constants[GEOMETRY_Z1], constants[GEOMETRY_Z1 + 1],
                             constants[GEOMETRY_Z1 + 2], angle, R1)
    rotation_product_into(R_W, R1.copy(), R1)
    p = np.empty(3)
    p_dot = np.empty(3)
    for r in range(3):          # p_WB + (R1 p_com)[0] and v_WB + (R1 p_com)[1]
        for k in range(2):
            total = 0.0         # as `cauchy_matvec`
            for i in range(k + 1):
                for s in range(3):
                    total += R1[i, r, s] * p_com[k - i, s]
            if k == 0:
                p[r] = q[BASE_POSITION + r] + total
            else:
                p_dot[r] = v[LINEAR_VELOCITY + r] + total
    return p, p_dot


@njit(**_OPTIONS)
def com_and_jacobian(x, constants):
    """The system COM in the world and its Jacobian with respect to the joint rates, in
    the base frame (MultibodyPlant's CalcJacobianCenterOfMassTranslationalVelocity with
    the base frame as measured-in and expressed-in frame, its joint columns), at the
    plant state x, from the arm geometry as `com_state`: c_B = exp(r1 hat(z1)) p_com(r2..rn)
    is the COM from the base origin (joint 1), d c_B / d r1 = z1 x c_B, and the other
    columns are the first-order series of p_com along each joint rate. Checked against
    MultibodyPlant in tests/test_kernels.py."""
    n = joint_count(x.shape[0])
    z1 = constants[GEOMETRY_Z1: GEOMETRY_Z1 + 3]
    R_WB = rotation_from_quaternion(x[QUATERNION: QUATERNION + 4])
    E1 = rotation_about_axis(z1, np.array([x[JOINT_POSITIONS]]))[0]   # exp(r1 hat(z1))
    r_rest = np.zeros((2, n - 1))   # r2..rn, with a unit rate along one joint at a time
    for j in range(n - 1):
        r_rest[0, j] = x[JOINT_POSITIONS + 1 + j]
    J_c = np.zeros((3, n))
    c_B = np.zeros(3)
    for j in range(max(n - 1, 1)):
        if n > 1:
            r_rest[1, :] = 0.0
            r_rest[1, j] = 1.0
        p_com = arm_series(r_rest, constants)[2]
        for r in range(3):
            value = 0.0
            rate = 0.0
            for t in range(3):
                value += E1[r, t] * p_com[0, t]
                rate += E1[r, t] * p_com[1, t]
            c_B[r] = value
            if n > 1:
                J_c[r, 1 + j] = rate
    J_c[:, 0] = cross(z1, c_B)
    p_com_W = np.zeros(3)
    for r in range(3):
        p_com_W[r] = (x[BASE_POSITION + r] + R_WB[r, 0] * c_B[0] + R_WB[r, 1] * c_B[1]
                      + R_WB[r, 2] * c_B[2])
    return p_com_W, J_c
