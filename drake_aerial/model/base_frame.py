"""The controller's base frame C and the plant's base frame B (pure math).

A model file's base link frame B may sit anywhere on the base; the kernels take the base
frame at the base COM on joint 1's axis (the paper's class). C is B translated by p_BC
(the same axes): the plant's state, logs and plots keep B, the controllers read the
state of C, and the base wrench is applied at C. With p_BC = 0 (every generated and
shipped model) nothing is converted.
"""

from __future__ import annotations

import numpy as np

from drake_aerial.math.so3 import rotation_from_quaternion
from drake_aerial.model.layouts import positions_layout, velocities_layout


def state_of_c(x_B: np.ndarray, p_BC: np.ndarray, n: int) -> np.ndarray:
    """The state (q, v) of C from the plant's state of B: p_WC = p_WB + R_WB p_BC and
    v_WC = v_WB + w_WB x (R_WB p_BC); the attitude, the angular velocity and the joints
    are B's."""
    return _shifted(x_B, np.asarray(p_BC, float), n)


def state_of_b(x_C: np.ndarray, p_BC: np.ndarray, n: int) -> np.ndarray:
    """The inverse of ``state_of_c``: the plant's state of B from the state of C."""
    return _shifted(x_C, -np.asarray(p_BC, float), n)


def _shifted(x: np.ndarray, p: np.ndarray, n: int) -> np.ndarray:
    """The state of the frame at offset p (in the base axes) from the frame of x."""
    out = np.array(x, dtype=float, copy=True)
    q_layout, v_layout = positions_layout(n), velocities_layout(n)
    q_size = q_layout.size
    R_WB = rotation_from_quaternion(out[q_layout.slice("quaternion_WB")])
    p_W = R_WB @ p
    w = out[q_size + v_layout.offset("w_WB_W"):][:3]
    out[q_layout.slice("p_WB")] += p_W
    start = q_size + v_layout.offset("v_WB_W")
    out[start:start + 3] += np.array([w[1] * p_W[2] - w[2] * p_W[1],
                                      w[2] * p_W[0] - w[0] * p_W[2],
                                      w[0] * p_W[1] - w[1] * p_W[0]])
    return out
