"""Gains for a robot of its own, scaled from a reference robot's (the paper's example).

Each channel of the cascade keeps the closed-loop natural frequency and damping ratio
(and, with an integral, all three poles) that the reference gains give the reference
robot at a reference configuration:

- the locked law (39) is F_d = m (-kp p_e - kv p_e_dot - ki ...): its gains are per unit
  mass already, so the COM's closed loop p_e_ddot = -kp p_e - kv p_e_dot is the same for
  any mass and kp, kv, ki carry over unchanged (as do its limits, in m/s^2);
- the shape law (27) closes M_f mu_f_e_dot = -k_gamma gamma_e - k_mu mu_f_e with
  M_f = P^T M P, the shape system's mass matrix in mu_f = (w0, r1a_dot, r2_dot..rn_dot)
  (control.shape). Channel i with effective inertia I_i and gains (k, k_d, k_i) has the
  poles of I_i s^3 + k_d s^2 + k s + k_i: they are unchanged when the three gains scale
  with I_i. Its gains are in N m/rad, N m s/rad: they scale with the inertia.

The effective inertia of a channel is 1 / (M_f^-1)_ii, the inertia it has when the
other channels are free (the inverse of the diagonal of M_f^-1), not M_f's diagonal
(the others locked). The decentralised law leaves the other channels free at a channel's
own frequency, and with these inertias the per-channel design is exact on average for
the coupled loop: the coupled poles sum to -tr(M_f^-1 k_mu) = -sum_i k_mu,i / I_i, the
sum of the per-channel poles, and the undamped coupled frequencies squared sum to
tr(M_f^-1 k_gamma) = sum_i k_gamma,i / I_i. With M_f's diagonal the coupled loop is
faster than designed, by the factors M_f,ii (M_f^-1)_ii >= 1 (4 on the paper's joint 2).

The attitude gains are one scalar for the three axes (Theorem 2's Lyapunov argument uses
J_a(xi)^T xi = xi): the attitude block's effective inertia (the inverse of M_f^-1's
attitude block, 3 x 3) has three principal inertias, and the scalar follows the
smallest, the fastest axis: its frequency and damping ratio are the reference's fastest
axis's, and no attitude axis is faster than that. (Following the largest or the mean
would make the fastest axis faster than the reference's on a robot whose attitude
inertia is more uneven than the reference's.)

Joint channels: joint 1's channel (r1a, link 1's angle about z1) follows the reference's
r1a channel; joints 2..n follow the reference's joints 2.. in order, and those beyond the
reference's last follow its last.
"""

import dataclasses

import numpy as np

from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.shape import shape_velocity_map
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.validation import BadInputError

#: The attitude block of mu_f = (w0, r_f_dot).
ATTITUDE = slice(0, 3)


def shape_mass_matrix(parameters: AerialManipulatorParameters, q, *,
                      model_url: str | None = None) -> np.ndarray:
    """M_f = P(R0)^T M(r) P(R0) at the plant positions q = (quaternion wxyz, p_WB, r):
    the shape system's mass matrix in mu_f, the one the shape law's closed loop (29)
    has (its w0 block in the base frame, its joint block for r1a, r2..rn)."""
    n = parameters.n
    q = np.asarray(q, dtype=float)
    if q.shape != (StateLayout(n).positions.size,) or not np.all(np.isfinite(q)):
        raise BadInputError(f"q has shape {q.shape}; the {n}-joint plant has "
                            f"{StateLayout(n).positions.size} finite positions")
    decomposition = DynamicsDecomposition(make_plant(parameters, url=model_url), n)
    d = decomposition.evaluate(q, np.zeros(StateLayout(n).velocities.size))
    P, _ = shape_velocity_map(d.R_WB, parameters.z1, n)
    M_f = P.T @ d.M @ P
    return 0.5 * (M_f + M_f.T)


@dataclasses.dataclass(frozen=True)
class ChannelInertias:
    """The inertias the channels of the shape law act on (kg m^2)."""
    attitude: np.ndarray  # the attitude block's principal effective inertias, ascending
    joints: np.ndarray    # joint channels r1a, r2..rn: 1 / (M_f^-1)_jj

    @property
    def attitude_scalar(self) -> float:
        """The one the scalar attitude gains follow: the smallest (the fastest axis)."""
        return float(self.attitude[0])

    @staticmethod
    def of(M_f: np.ndarray) -> "ChannelInertias":
        M_inv = np.linalg.inv(M_f)
        attitude = np.linalg.eigvalsh(np.linalg.inv(M_inv[ATTITUDE, ATTITUDE]))
        return ChannelInertias(attitude=attitude, joints=1.0 / np.diag(M_inv)[3:])


def reference_channels(n: int, n_reference: int) -> np.ndarray:
    """The reference's joint channel (0-based) each of the n joint channels follows."""
    return np.minimum(np.arange(n), n_reference - 1)


def scaled_gains(parameters: AerialManipulatorParameters, q,
                 reference_parameters: AerialManipulatorParameters, reference_q,
                 config: ControllerConfig, *, model_url: str | None = None,
                 reference_model_url: str | None = None) -> ControllerConfig:
    """``config`` (the reference's gains) with the shape law's gains scaled to
    ``parameters`` at q, so that every channel has the closed-loop poles ``config`` gives
    ``reference_parameters`` at ``reference_q`` (module docstring); q, reference_q: plant
    positions (quaternion wxyz, p_WB, r). The locked law's gains, the limits and every
    other setting carry over unchanged."""
    n_reference = reference_parameters.n
    config.validate(n_reference)
    own = ChannelInertias.of(shape_mass_matrix(parameters, q, model_url=model_url))
    reference = ChannelInertias.of(shape_mass_matrix(
        reference_parameters, reference_q, model_url=reference_model_url))
    attitude = own.attitude_scalar / reference.attitude_scalar
    channels = reference_channels(parameters.n, n_reference)
    joints = own.joints / reference.joints[channels]

    def joint_gains(values):
        per_joint = np.broadcast_to(np.asarray(values, dtype=float), (n_reference,))
        return (per_joint[channels] * joints).tolist()

    return dataclasses.replace(
        config, kp=list(config.kp), kv=list(config.kv), ki=list(config.ki),
        k_xi=config.k_xi * attitude, k_omega=config.k_omega * attitude,
        k_r=joint_gains(config.k_r), k_rdot=joint_gains(config.k_rdot),
        ki_r=joint_gains(config.ki_r)).validate(parameters.n)


def channel_poles(inertia: float, stiffness: float, damping: float,
                  integral: float = 0.0) -> np.ndarray:
    """The poles of one linearised channel, I s^2 + k_d s + k (times s, plus k_i, with an
    integral), sorted by real then imaginary part."""
    if integral == 0.0:  # the quadratic's closed form
        root = np.sqrt(complex(damping * damping - 4.0 * inertia * stiffness))
        poles = np.array([(-damping - root) / (2.0 * inertia),
                          (-damping + root) / (2.0 * inertia)])
    else:
        poles = np.roots([inertia, damping, stiffness, integral]).astype(complex)
    return np.sort_complex(poles)


def natural_frequency(inertia, stiffness) -> np.ndarray:
    """sqrt(k / I) (rad/s) of a channel without its damping."""
    return np.sqrt(np.asarray(stiffness, dtype=float) / np.asarray(inertia, dtype=float))


def damping_ratio(inertia, stiffness, damping) -> np.ndarray:
    """k_d / (2 sqrt(k I)) of a channel."""
    return np.asarray(damping, dtype=float) / (
        2.0 * np.sqrt(np.asarray(stiffness, dtype=float) * np.asarray(inertia, dtype=float)))


def condition_28(parameters: AerialManipulatorParameters, config: ControllerConfig,
                 times, positions, *, model_url: str | None = None) -> dict:
    """Theorem 2's condition (28), min k_mu > lambda_max(M_f_dot) / 2, along the plant
    positions ``positions`` (one row per time, e.g. `plan_positions` of a plan), M_f_dot
    by central differences of M_f between the rows. Returns k_mu_min,
    half_max_eig_M_f_dot and holds."""
    n = parameters.n
    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    if len(times) < 2 or positions.shape[0] != len(times):
        raise BadInputError(f"condition (28) needs >= 2 times and one row of positions "
                            f"per time; got {len(times)} and {positions.shape[0]}")
    decomposition = DynamicsDecomposition(make_plant(parameters, url=model_url), n)
    zero_velocity = np.zeros(StateLayout(n).velocities.size)
    M_f = []
    for q in positions:
        d = decomposition.evaluate(q, zero_velocity)
        P, _ = shape_velocity_map(d.R_WB, parameters.z1, n)
        M_f.append(P.T @ d.M @ P)
    M_f_dot = np.gradient(np.array(M_f), times, axis=0)
    half_max = 0.5 * max(float(np.linalg.eigvalsh(0.5 * (m + m.T)).max()) for m in M_f_dot)
    k_mu = float(np.diag(config.k_mu(n)).min())
    return {"k_mu_min": k_mu, "half_max_eig_M_f_dot": half_max, "holds": k_mu > half_max}


def plan_positions(plan) -> np.ndarray:
    """The plant positions (quaternion wxyz, p_WB, r) of every row of a planning.plan.Plan."""
    return np.hstack([plan.block("q_WB_"), plan.block("p_WB_"), plan.block("r_")])
