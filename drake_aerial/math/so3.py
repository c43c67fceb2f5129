"""SO(3) maps used by the paper: exp/log, Lemma 1's decomposition R = R_l exp(theta z^),
the tangent map (10) and the Jacobian J_a of exponential coordinates in (22).

Functions accept floats; `f_Rl`, `lemma1_decompose` and `f_theta_dot` are written once
and also accept `Jet` rotations, so their time derivatives come out exactly. These are
the definitions; `so3_kernels` compiles the ones the control tick needs.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from drake_aerial.math.jet import Jet, atan2, cross, dot, hat, vee
from drake_aerial.validation import BadInputError

__all__ = [
    "SingularConfigurationError", "hat", "vee", "exp_so3", "log_so3", "f_Rl",
    "lemma1_decompose", "f_theta_dot", "J_a", "unit_perpendicular", "lemma1_rate_gradient",
    "quaternion_wxyz", "rotation_from_quaternion", "exponential_coordinates",
    "lemma1_rate_gradient_dot",
]

#: Below this value of 1 + z^T R z, eq. (6) is treated as singular (R z = -z).
TILT_MARGIN_MIN = 1e-9


class SingularConfigurationError(BadInputError):
    """A configuration at which one of the paper's maps is not defined."""


def exp_so3(xi) -> np.ndarray:
    """exp(hat(xi)) by Rodrigues' formula, with series coefficients near 0."""
    xi = np.asarray(xi, dtype=float)
    theta2 = float(xi @ xi)
    if theta2 < 1e-8:
        a = 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0
        b = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0
    else:
        theta = math.sqrt(theta2)
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / theta2
    K = hat(xi)
    return np.eye(3) + a * K + b * (K @ K)


def quaternion_wxyz(R: np.ndarray) -> np.ndarray:
    """(w, x, y, z) with w >= 0 by Shepperd's method (accurate at every angle)."""
    t = np.trace(R)
    diag = (t, R[0, 0], R[1, 1], R[2, 2])
    i = int(np.argmax(diag))
    if i == 0:
        w = 0.5 * math.sqrt(1.0 + t)
        q = np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
                      (R[1, 0] - R[0, 1]) / (4 * w)])
    else:
        j, k = (i % 3) + 1, ((i + 1) % 3) + 1  # cyclic successors among x, y, z
        a, b, c = i - 1, j - 1, k - 1
        s = 0.5 * math.sqrt(max(1.0 + 2.0 * R[a, a] - t, 0.0))
        q = np.empty(4)
        q[i] = s
        q[0] = (R[c, b] - R[b, c]) / (4 * s)
        q[j] = (R[b, a] + R[a, b]) / (4 * s)
        q[k] = (R[c, a] + R[a, c]) / (4 * s)
    return q if q[0] >= 0.0 else -q


def rotation_from_quaternion(wxyz) -> np.ndarray:
    """The rotation of the quaternion (w, x, y, z), normalised (it need not be a unit)."""
    w, x, y, z = np.asarray(wxyz, dtype=float).tolist()
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return np.array([
        [1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
        [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
        [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)]])


def log_so3(R) -> np.ndarray:
    """The exponential coordinates xi, |xi| <= pi, with exp(hat(xi)) = R."""
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"log_so3 needs a 3x3 rotation matrix, got shape {R.shape}")
    return exponential_coordinates(quaternion_wxyz(R))


def exponential_coordinates(q: np.ndarray) -> np.ndarray:
    """xi with exp(hat(xi)) = R(q) for a unit quaternion q = (w, v) of either sign:
    |xi| = 2 atan2(|v|, w) in [0, 2 pi) (w >= 0 gives |xi| <= pi; the hybrid error's
    extended branch, w < 0, the rest)."""
    v = q[1:]
    s = math.sqrt(float(v @ v))
    if s < 1e-300:
        # w = +1: identity. (w = -1, |xi| = 2 pi, is outside every ball we use.)
        return np.zeros(3)
    # 2 atan2(|v|, w) / |v|, written to stay accurate as |v| -> 0.
    return (2.0 * math.atan2(s, q[0]) / s) * v


def unit_perpendicular(z) -> np.ndarray:
    """A fixed unit vector perpendicular to z (the reference for angles about z)."""
    return _unit_perpendicular(tuple(float(value) for value in np.ravel(z))).copy()


@lru_cache(maxsize=64)
def _unit_perpendicular(z: tuple) -> np.ndarray:
    z = np.asarray(z, dtype=float)
    helper = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = helper - (helper @ z) * z
    return x / np.linalg.norm(x)


def tilt_margin(R, z):
    """1 + z^T R z: zero exactly where Lemma 1 is singular (R z = -z)."""
    return 1.0 + dot(z, R @ z)


def check_tilt(margin: float, z, time=None) -> None:
    """Raises the one-line Lemma 1 error when the tilt margin is below TILT_MARGIN_MIN."""
    if margin < TILT_MARGIN_MIN:
        where = "" if time is None else f" at t={time:.6g} s"
        raise SingularConfigurationError(
            f"Lemma 1 is singular{where}: R z = -z for z={np.round(z, 6).tolist()} "
            f"(1 + z^T R z = {margin:.3g})")


def f_Rl(R, z, *, time=None):
    """Eq. (6): the rotation of least angle taking z to R z (R may be a jet)."""
    z = np.asarray(z, dtype=float)
    Rz = R @ z
    denominator = 1.0 + dot(z, Rz)
    margin = float(denominator.value if isinstance(denominator, Jet) else denominator)
    check_tilt(margin, z, time)
    W = hat(cross(z, Rz))
    return np.eye(3) + W + (W @ W) / denominator


def lemma1_decompose(R, z, *, time=None, theta_branch=None):
    """Lemma 1: R = R_l exp(theta hat(z)); returns (R_l, theta).

    ``theta_branch`` picks the representative of theta nearest to it (theta is defined
    modulo 2 pi); by default theta is in (-pi, pi].
    """
    z = np.asarray(z, dtype=float)
    R_l = f_Rl(R, z, time=time)
    R_p = R_l.T @ R  # eq. (7)
    x = unit_perpendicular(z)
    y = cross(z, x)
    sin_theta = dot(y, R_p @ x)
    cos_theta = dot(x, R_p @ x)
    if isinstance(R, Jet):
        theta0 = math.atan2(float(sin_theta.value), float(cos_theta.value))
        theta0 = _nearest_branch(theta0, theta_branch)
        return R_l, atan2(sin_theta, cos_theta, value=theta0)
    theta = math.atan2(float(sin_theta), float(cos_theta))
    return R_l, _nearest_branch(theta, theta_branch)


def _nearest_branch(angle: float, near) -> float:
    if near is None:
        return angle
    return angle + 2.0 * math.pi * round((near - angle) / (2.0 * math.pi))


def f_theta_dot(R_dot, R, z) -> float:
    """Eq. (10): theta_dot = <(R_p^T R_p_dot)^vee, z> for the decomposition of R."""
    R_jet = Jet(np.stack([np.asarray(R, float), np.asarray(R_dot, float)]))
    R_l = f_Rl(R_jet, z)
    R_p = R_l.T @ R_jet
    rate = R_p.T @ R_p.differentiate()
    return float(np.dot(vee(rate.value), z))


def J_a(xi) -> np.ndarray:
    """Eq. (22): xi_dot = J_a(xi) omega for R = exp(hat(xi)) and body rate omega.

    This is the inverse right Jacobian of SO(3); it is singular only at |xi| = 2 pi.
    """
    xi = np.asarray(xi, dtype=float)
    theta = math.sqrt(float(xi @ xi))
    if theta > 2.0 * math.pi - 1e-6:
        raise SingularConfigurationError(
            f"J_a is singular at |xi| = 2 pi (|xi| = {theta:.9g})")
    if theta < 1e-4:
        coefficient = 1.0 / 12.0 + theta * theta / 720.0
    else:
        coefficient = 1.0 / (theta * theta) - 1.0 / (2.0 * theta * math.tan(theta / 2.0))
    K = hat(xi)
    return np.eye(3) + 0.5 * K + coefficient * (K @ K)


def lemma1_rate_gradient(R, z) -> np.ndarray:
    """a(R) with theta_dot = a^T omega for R = R_l exp(theta hat(z)), omega the body rate.

    The closed form of the tangent map (10): a = (z + R^T z) / (1 + z^T R z).
    """
    z = np.asarray(z, dtype=float)
    u = np.asarray(R).T @ z
    return (z + u) / (1.0 + float(z @ u))


def lemma1_rate_gradient_dot(R, omega, z) -> np.ndarray:
    """d a(R(t)) / dt along R_dot = R hat(omega)."""
    z = np.asarray(z, dtype=float)
    u = np.asarray(R).T @ z
    u_dot = cross(u, omega)  # d/dt (R^T z) = -hat(omega) R^T z
    denominator = 1.0 + float(z @ u)
    return u_dot / denominator - (z + u) * float(z @ u_dot) / denominator**2
