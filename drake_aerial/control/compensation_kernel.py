"""The momentum observers' tick compiled (numba) on flat float64 arrays: one call per
control tick.

The readable definitions are `compensation.py`'s (`com_residual`, `com_known_force`,
`shape_residual`, `shape_known_force`, `observer_step`); `tests/test_compensation.py`
checks this kernel against them.
"""


import numpy as np
from numba import njit

from drake_aerial.control.layouts import (
    ESTIMATE_F_HAT, ESTIMATE_TAU_HAT, OBSERVER, estimate_size, observer_constants_layout,
    observer_memory_offsets)
from drake_aerial.dynamics.decomposition_kernel import project
from drake_aerial.math.jet_kernels import matvec
from drake_aerial.math.so3_kernels import rotation_from_quaternion
from drake_aerial.model.geometry_kernels import com_state
from drake_aerial.model.layouts import (
    BASE_POSITION, COMMAND_F0_Z1, COMMAND_F0_Z1PERP, COMMAND_TAU0, QUATERNION, shape_size,
    split_state)

_OPTIONS = {"cache": True, "nogil": True}


def observer_constants(config, parameters, m: float, period: float) -> np.ndarray:
    """The constants of `observer_tick` for the model ``parameters`` as one float64 array
    (`control.layouts.observer_constants_layout`): the controller model's mass ``m``,
    the control period, and the filter gain and the estimate's bounds of ``config``
    (CompensationConfig)."""
    n = parameters.n
    return observer_constants_layout(n).pack(
        m=m, period=period, alpha=config.filter_gain(period), z1=parameters.z1,
        z1_perp=parameters.z1_perp, g_W=[0.0, 0.0, -parameters.gravity],
        limits=config.limits(n))


@njit(**_OPTIONS)
def observer_tick(x, applied, memory, constants, geometry, M_drake, bias, p_com_W, J_c,
                  shape):
    """The observers' memory one tick on, at the plant state x = (q, v) and the applied
    input (<F0, z1>, <F0, z1_perp>, tau0, tau_r) of the actuator model; ``geometry`` is
    the model's `geometry_constants` (for the COM), the plant terms those of
    `DynamicsDecomposition.plant_terms_of_state` (read only when ``shape``). The first
    tick only records the state (the estimate stays at zero). ``memory`` is laid out as
    `control.layouts.observer_memory_layout`, the estimate first."""
    q, v, n = split_state(x)
    size = shape_size(n)
    c = constants
    m, period, alpha = c[OBSERVER.m], c[OBSERVER.period], c[OBSERVER.alpha]
    z1, z1_perp = c[OBSERVER.z1: OBSERVER.z1 + 3], c[OBSERVER.z1_perp: OBSERVER.z1_perp + 3]
    g_W = c[OBSERVER.g_W: OBSERVER.g_W + 3]
    limits = c[OBSERVER.limits: OBSERVER.limits + estimate_size(n)]
    out = memory.copy()
    at_v, at_mu, at_M = observer_memory_offsets(n)
    started = memory[-1] > 0.5
    R_WB = rotation_from_quaternion(q[QUATERNION: QUATERNION + 4])
    F0_B = applied[COMMAND_F0_Z1] * z1 + applied[COMMAND_F0_Z1PERP] * z1_perp
    _, v_com = com_state(x, geometry)
    known_com = matvec(R_WB, F0_B) + m * g_W
    if started:
        for r in range(3):
            raw = m * (v_com[r] - memory[at_v + r]) / period - memory[at_v + 3 + r]
            value = memory[ESTIMATE_F_HAT + r] + alpha * (raw - memory[ESTIMATE_F_HAT + r])
            out[ESTIMATE_F_HAT + r] = min(max(value, -limits[ESTIMATE_F_HAT + r]),
                                          limits[ESTIMATE_F_HAT + r])
    out[at_v: at_v + 3] = v_com
    out[at_v + 3: at_v + 6] = known_com
    if shape:
        _, S_E, M, C_mu, mu = project(R_WB, q[BASE_POSITION: BASE_POSITION + 3], v,
                                      M_drake, bias, p_com_W, J_c)
        known = np.zeros(size)
        for t in range(size):
            s = applied[COMMAND_TAU0 + t] - C_mu[t]
            for r in range(3):
                s += S_E[r, t] * F0_B[r]
            known[t] = s
        if started:
            for t in range(size):
                s = 0.0
                for e in range(size):
                    s += memory[at_M + t * size + e] * (mu[e] - memory[at_mu + e])
                raw = s / period - memory[at_mu + size + t]
                at = ESTIMATE_TAU_HAT + t
                value = memory[at] + alpha * (raw - memory[at])
                out[at] = min(max(value, -limits[at]), limits[at])
        out[at_mu: at_mu + size] = mu
        out[at_mu + size: at_mu + 2 * size] = known
        out[at_M: at_M + size * size] = M.ravel()
    out[-1] = 1.0
    return out
