"""The momentum observers' tick compiled (numba) on flat float64 arrays: one call per
control tick.

The readable definitions are `compensation.py`'s (`com_residual`, `com_known_force`,
`shape_residual`, `shape_known_force`, `observer_step`); `tests/test_compensation.py`
checks this kernel against them.
"""


import numpy as np
from numba import njit

from drake_aerial.dynamics.decomposition_kernel import project
from drake_aerial.math.jet_kernels import matvec
from drake_aerial.math.so3_kernels import rotation_from_quaternion
from drake_aerial.planning.flatness_kernels import com_state

_OPTIONS = {"cache": True, "nogil": True}


def memory_size(n: int) -> int:
    """(estimate (6 + n), v_com and the COM's known force at the last tick (3 + 3), mu
    and the shape system's known force there (2 (3 + n)), M there ((3 + n)^2), started)."""
    return 6 + n + 6 + 2 * (3 + n) + (3 + n) ** 2 + 1


def observer_constants(m, period, alpha, z1, z1_perp, g_W, limits) -> np.ndarray:
    """The constant arguments of `observer_tick` as one float64 array."""
    return np.concatenate([[m, period, alpha], z1, z1_perp, g_W, limits]).astype(float)


@njit(**_OPTIONS)
def observer_tick(x, applied, memory, constants, geometry, M_drake, bias, p_com_W, J_c,
                  shape):
    """The observers' memory one tick on, at the plant state x = (q, v) and the applied
    input (<F0, z1>, <F0, z1_perp>, tau0, tau_r) of the actuator model; ``geometry`` is
    the model's `proposition1_constants` (for the COM), the plant terms those of
    `DynamicsDecomposition.plant_terms_of_state` (read only when ``shape``). The first
    tick only records the state (the estimate stays at zero)."""
    n = (x.shape[0] - 13) // 2
    size = 3 + n
    m, period, alpha = constants[0], constants[1], constants[2]
    z1, z1_perp, g_W = constants[3:6], constants[6:9], constants[9:12]
    limits = constants[12: 12 + 6 + n]
    out = memory.copy()
    at_v = 6 + n
    at_mu = at_v + 6
    at_M = at_mu + 2 * size
    started = memory[-1] > 0.5
    R_WB = rotation_from_quaternion(x[0:4])
    F0_B = applied[0] * z1 + applied[1] * z1_perp
    _, v_com = com_state(x, geometry)
    known_com = matvec(R_WB, F0_B) + m * g_W
    if started:
        for r in range(3):
            raw = m * (v_com[r] - memory[at_v + r]) / period - memory[at_v + 3 + r]
            value = memory[r] + alpha * (raw - memory[r])
            out[r] = min(max(value, -limits[r]), limits[r])
    out[at_v: at_v + 3] = v_com
    out[at_v + 3: at_v + 6] = known_com
    if shape:
        q, v = x[: 7 + n], x[7 + n:]
        c, S_E, M, C_mu, mu = project(R_WB, q[4:7], v, M_drake, bias, p_com_W, J_c)
        known = np.zeros(size)
        for t in range(size):
            s = applied[2 + t] - C_mu[t]
            for r in range(3):
                s += S_E[r, t] * F0_B[r]
            known[t] = s
        if started:
            for t in range(size):
                s = 0.0
                for e in range(size):
                    s += memory[at_M + t * size + e] * (mu[e] - memory[at_mu + e])
                raw = s / period - memory[at_mu + size + t]
                value = memory[3 + t] + alpha * (raw - memory[3 + t])
                out[3 + t] = min(max(value, -limits[3 + t]), limits[3 + t])
        out[at_mu: at_mu + size] = mu
        out[at_mu + size: at_mu + 2 * size] = known
        out[at_M: at_M + size * size] = M.ravel()
    out[-1] = 1.0
    return out
