"""The controller's base frame C and the plant's base frame B (pure math).

A model file's base link frame B may sit anywhere on the base; the kernels take the base
frame at the base COM on joint 1's axis (the paper's class). C is B translated by p_BC
(the same axes): the plant's state, logs and plots keep B, the controllers read the
state of C, and the base wrench is applied at C. With p_BC = 0 (every generated and
shipped model) nothing is converted.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from drake_aerial.model.layouts import positions_layout, velocities_layout


def state_of_c(x_B: np.ndarray, p_BC: np.ndarray, n: int) -> np.ndarray:
    """The state (q, v) of C from the plant's state of B: p_WC = p_WB + R_WB p_BC and
    v_WC = v_WB + w_WB x (R_WB p_BC); the attitude, the angular velocity and the joints
    are B's."""
    return _shifted(x_B, np.asarray(p_BC, float), n)


def state_of_b(x_C: np.ndarray, p_BC: np.ndarray, n: int) -> np.ndarray:
    """The inverse of ``state_of_c``: the plant's state of B from the state of C."""
    return _shifted(x_C, -np.asarray(p_BC, float), n)


@lru_cache
def _offsets(n: int) -> tuple[slice, slice, int, int]:
    """(quaternion, p_WB, the start of w_WB_W, the start of v_WB_W) in the state (q, v);
    read once per n: the conversion runs at every control tick."""
    q_layout, v_layout = positions_layout(n), velocities_layout(n)
    return (q_layout.slice("quaternion_WB"), q_layout.slice("p_WB"),
            q_layout.size + v_layout.offset("w_WB_W"), q_layout.size + v_layout.offset("v_WB_W"))


def _shifted(x: np.ndarray, p: np.ndarray, n: int) -> np.ndarray:
    """The state of the frame at offset p (in the base axes) from the frame of x. In
    floats, not arrays: it runs at every control tick (so3.rotation_from_quaternion's
    rotation, applied to p)."""
    quaternion, position, w_start, v_start = _offsets(n)
    out = np.array(x, dtype=float, copy=True)
    qw, qx, qy, qz = out[quaternion].tolist()
    px, py, pz = p.tolist()
    s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    p0 = (1.0 - s * (qy * qy + qz * qz)) * px + s * (qx * qy - qw * qz) * py \
        + s * (qx * qz + qw * qy) * pz
    p1 = s * (qx * qy + qw * qz) * px + (1.0 - s * (qx * qx + qz * qz)) * py \
        + s * (qy * qz - qw * qx) * pz
    p2 = s * (qx * qz - qw * qy) * px + s * (qy * qz + qw * qx) * py \
        + (1.0 - s * (qx * qx + qy * qy)) * pz
    out[position] += (p0, p1, p2)
    w0, w1, w2 = out[w_start:w_start + 3].tolist()
    out[v_start:v_start + 3] += (w1 * p2 - w2 * p1, w2 * p0 - w0 * p2, w0 * p1 - w1 * p0)
    return out
