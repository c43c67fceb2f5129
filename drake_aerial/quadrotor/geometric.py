"""Lee, Leok & McClamroch (2010), "Geometric tracking control of a quadrotor UAV on
SE(3)", in Drake's z-up world (pure math).

Translation (their eqs. 15-16, here on the system COM, for which m p_ddot = f R e3 + m g
holds with the arm attached): F = m (a_fb + p_d_ddot) - m g, a_fb = -k_x e_x - k_v e_v
(- k_i * integral: the same integral and saturation as the paper platform's locked law
(39), so that both reject the model's weight error alike); b3,d = F / |F|; f = F . R e3.
Here e3 is the body's thrust axis t, z1_perp (the base's z within the model's
tolerance, reference.check_planar_arm; exactly it for a generated model).
Attitude (their eqs. 10-11, 17): e_R = 1/2 vee(R_d^T R - R^T R_d), e_Omega = Omega - R^T
R_d Omega_d, and the body angular acceleration the torque must produce,
alpha = -k_R e_R - k_Omega e_Omega - hat(Omega) R^T R_d Omega_d + R^T R_d Omega_d_dot
(their torque is J alpha + Omega x J Omega; the systems layer evaluates that with the
controller model's inverse dynamics, so the arm's reaction is fed forward too).
Omega_d and its rate are taken from the reference attitude (the feedback's own
derivatives are left out, as usual in implementations of the law).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_aerial.math.jet import hat, vee
from drake_aerial.quadrotor.reference import thrust_basis
from drake_aerial.validation import BadInputError


@dataclass
class AttitudeCommand:
    R_d: np.ndarray       # desired base attitude
    thrust: float         # f along the body z axis (N)
    alpha: np.ndarray     # body angular acceleration to produce (rad/s^2, base frame)
    e_R: np.ndarray
    e_Omega: np.ndarray


def desired_attitude(F: np.ndarray, u_reference: np.ndarray, u: np.ndarray,
                     t=(0.0, 0.0, 1.0)) -> np.ndarray:
    """R_d with R_d t = F / |F| (t: the thrust axis, the base's z) and R_d u the
    projection of ``u_reference`` (the reference base's u axis, in the world) onto the
    plane normal to it (Lee's b1,d)."""
    b3 = F / np.linalg.norm(F)
    w = u_reference - (u_reference @ b3) * b3
    norm = np.linalg.norm(w)
    if not norm > 1e-9:
        raise BadInputError("the quadrotor's heading is undefined: the reference joint axis "
                            "is parallel to the thrust direction")
    w = w / norm
    return np.column_stack([w, np.cross(b3, w), b3]) @ thrust_basis(
        u, np.asarray(t, float)).T


def attitude_law(*, R: np.ndarray, Omega: np.ndarray, F: np.ndarray, R_d: np.ndarray,
                 Omega_d: np.ndarray, Omega_d_dot: np.ndarray, k_R: float,
                 k_Omega: float, t=(0.0, 0.0, 1.0)) -> AttitudeCommand:
    """Thrust (along the body's thrust axis t, the base's z) and body angular
    acceleration of the geometric law (module docstring)."""
    e_R = 0.5 * vee(R_d.T @ R - R.T @ R_d)
    relative = R.T @ R_d
    e_Omega = Omega - relative @ Omega_d
    alpha = (-k_R * e_R - k_Omega * e_Omega - hat(Omega) @ relative @ Omega_d
             + relative @ Omega_d_dot)
    return AttitudeCommand(R_d=R_d, thrust=float(F @ (R @ np.asarray(t, float))),
                           alpha=alpha, e_R=e_R, e_Omega=e_Omega)
