"""The flat-output trajectories compiled (numba): y1,d(t) with its derivatives 0..K-1 as
one call per tick, packed as the FlatOutputTrajectorySource's ports are
[R_WE (K x 9), p_WE (K x 3), r2..rn (K x (n - 1))].

The readable definitions are `trajectories.py`'s `pose` and `jet` methods;
`tests/test_kernels.py` checks each kernel against them.
"""

import math

import numpy as np
from numba import njit

from drake_aerial.math.jet_kernels import cauchy_matmul, rotation_about_axis, to_derivatives

_OPTIONS = {"cache": True, "nogil": True}

#: The degree-9 C^4 smoothstep's coefficients (trajectories._SMOOTHSTEP), lowest first.
SMOOTHSTEP = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0])


@njit(**_OPTIONS)
def joint_references(t, joints, count):
    """r_j = value + amplitude sin(2 pi frequency t + phase), derivatives (count, n - 1);
    joints (n - 1, 4) = (value, amplitude, frequency, phase) per joint (JointReference)."""
    out = np.zeros((count, joints.shape[0]))
    for j in range(joints.shape[0]):
        w = 2.0 * math.pi * joints[j, 2]
        for k in range(count):
            out[k, j] = joints[j, 1] * w ** k * math.sin(w * t + joints[j, 3] + k * math.pi / 2.0)
        out[0, j] += joints[j, 0]
    return out


@njit(**_OPTIONS)
def _pack(R, p, r):
    count = R.shape[0]
    return np.concatenate((R.reshape(count * 9), p.reshape(count * 3),
                           r.reshape(count * r.shape[1])))


#: A body that compiled callers share: numba inlines it (its IR) in each, so that it is
#: not also compiled on its own. Called from Python, it compiles as any.
_INLINED = dict(_OPTIONS, inline="always")
#: The screw's numbers in `screw_flat_output_packed`'s ``screw`` array: radius, angular
#: rate, handedness, climb rate, offset (3), the unit attitude axis (3), attitude rate
#: and phase.
SCREW_SIZE = 12


@njit(**_OPTIONS)
def screw_flat_output_packed(t, screw, joints, count):
    """`screw_flat_output` with the screw's numbers in one array (SCREW_SIZE)."""
    return screw_flat_output(t, screw[0], screw[1], screw[2], screw[3], screw[4:7],
                             screw[7:10], screw[10], screw[11], joints, count)


@njit(**_INLINED)
def screw_flat_output(t, radius, angular_rate, handedness, climb_rate, offset, axis,
                      attitude_rate, attitude_phase, joints, count):
    """ScrewTrajectory.pose and the joint references at t (derivatives 0..count-1),
    packed; ``axis`` is the unit attitude axis."""
    w = angular_rate
    p = np.zeros((count, 3))
    for k in range(count):
        phase = w * t + k * math.pi / 2.0
        p[k, 0] = radius * w ** k * math.cos(phase)
        p[k, 1] = handedness * radius * w ** k * math.sin(phase)
    for r in range(3):
        p[0, r] += offset[r]
    p[0, 2] += climb_rate * t
    if count > 1:
        p[1, 2] += climb_rate
    angle = np.zeros(count)  # Taylor coefficients of the attitude angle
    angle[0] = attitude_rate * t + attitude_phase
    if count > 1:
        angle[1] = attitude_rate
    R = to_derivatives(rotation_about_axis(axis, angle).reshape(count, 9))
    return _pack(R, p, joint_references(t, joints, count))


@njit(**_OPTIONS)
def waypoint_flat_output(t, times, positions, rotations, axes, angles, joints, count):
    """WaypointTrajectory.pose and the joint references at t, packed: the segment's
    smoothstep s(t) moves the position along the straight segment and the attitude along
    the geodesic R_i exp(s angle_i hat(axis_i)) (axes, angles of R_i^T R_{i+1})."""
    last = times.shape[0] - 2
    i = np.searchsorted(times, t, side="right") - 1
    i = min(max(i, 0), last)
    duration = times[i + 1] - times[i]
    tau = min(max((t - times[i]) / duration, 0.0), 1.0)
    # Derivatives in t of s((t - t_i) / duration): the polynomial's k-th derivative / d^k.
    s = np.zeros(count)
    poly = SMOOTHSTEP.copy()
    for k in range(count):
        value = 0.0
        for e in range(poly.shape[0] - 1, -1, -1):
            value = value * tau + poly[e]
        s[k] = value / duration ** k
        derived = np.zeros(poly.shape[0])
        for e in range(1, poly.shape[0]):
            derived[e - 1] = e * poly[e]
        poly = derived
    p = np.zeros((count, 3))
    for k in range(count):
        for r in range(3):
            p[k, r] = s[k] * (positions[i + 1, r] - positions[i, r])
    for r in range(3):
        p[0, r] += positions[i, r]
    R = np.zeros((count, 9))
    if angles[i] < 1e-12:
        R[0] = rotations[i].copy().reshape(9)
    else:
        angle = np.zeros(count)  # Taylor coefficients of s(t) angle
        factorial = 1.0
        for k in range(count):
            if k > 0:
                factorial *= k
            angle[k] = s[k] / factorial * angles[i]
        start = rotations[i].copy().reshape(1, 3, 3)
        padded = np.zeros((count, 3, 3))
        padded[0] = start[0]
        R = to_derivatives(cauchy_matmul(padded, rotation_about_axis(axes[i], angle))
                           .reshape(count, 9))
    return _pack(R, p, joint_references(t, joints, count))
