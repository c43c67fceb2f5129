"""The cascade's laws at one tick compiled (numba) as one call: the locked law's integral
(39) one period on, the locked law's F_d with its derivatives and the shape law (27), by
the very kernels the blocks call one by one (control.locked_kernel,
control.shape_kernel), on the same arguments in the same order, but for the COM and the
blocks of y2, read once for the three (the fused controller: systems.fused_controller;
control.cascade_tick)."""

import numpy as np
from numba import njit

from drake_aerial.control.locked_kernel import integral_step_at, locked_tick_at
from drake_aerial.control.shape_kernel import OK, shape_tick_at
from drake_aerial.model.geometry_kernels import com_and_jacobian, com_state
from drake_aerial.model.layouts import joint_count
from drake_aerial.planning.layouts import y2_blocks

_OPTIONS = {"cache": True, "nogil": True}
#: A body that compiled callers share: numba inlines it (its IR) in each, so that it is
#: not also compiled on its own (numba optimizes a callee's code for itself and again in
#: the module of each caller it is linked into). Called from Python, it compiles as any.
_INLINED = dict(_OPTIONS, inline="always")

#: Status of `laws_tick` when F_d - m g is too close to R0 z1 (the locked law's margin);
#: the shape law's own statuses (control.shape_kernel: OK, THEOREM1_SINGULAR,
#: LEMMA1_SINGULAR) otherwise.
LOCKED_SINGULAR = -1


@njit(**_INLINED)
def laws_tick(x, y2, integral, memory, M_drake, bias, integrate_position, integrate_joints,
              period, margin_min, locked_constants, shape_constants, geometry):
    """At the plant state x with the flatness inverse's y2 (its port's layout): the
    locked law's integral one ``period`` on (when ``integrate_position``: integral_step),
    F_d from the integral before it (locked_tick) and the shape law on F_d with the
    plant's mass matrix and bias term (shape_tick_on_model, its joint integral moving
    when ``integrate_joints``), the COM (com_state) and y2's blocks (y2_blocks) computed
    once for the three (their `*_at` forms). Returns (status, margin, the next integral,
    command, diagnostics, the next memory); when the locked law's margin is below
    ``margin_min`` (status LOCKED_SINGULAR), the shape law is not evaluated and the last
    three are the shape law's zeros and ``memory``."""
    p, p_dot = com_state(x, geometry)     # one COM and one y2 reading for the three
    p_d, R0l_t, r_f_t = y2_blocks(y2, joint_count(x.shape[0]))
    next_integral = integral.copy()
    if integrate_position:
        next_integral = integral_step_at(p - p_d[0], integral, locked_constants,
                                         period)[1]
    F_d, margin, _ = locked_tick_at(x, p, p_dot, p_d, R0l_t, integral, locked_constants)
    if margin < margin_min:
        return (LOCKED_SINGULAR, margin, next_integral, np.zeros(0), np.zeros(0),
                memory.copy())
    p_com_W, J_c = com_and_jacobian(x, geometry)
    status, margin, command, diagnostics, next_memory = shape_tick_at(
        x, R0l_t, r_f_t, F_d.ravel(), M_drake, bias, p_com_W, J_c, memory.copy(),
        integrate_joints, shape_constants)
    return status, margin, next_integral, command, diagnostics, next_memory


#: The fused tick's memory group: [r1a, phi] (the flatness inverse's branches) from
#: TICK_BRANCHES, the locked law's integral (3) from TICK_INTEGRAL, the shape law's
#: memory (control.layouts.shape_memory_layout) from TICK_SHAPE_MEMORY on.
TICK_BRANCHES, TICK_INTEGRAL, TICK_SHAPE_MEMORY = 0, 2, 5


@njit(**_OPTIONS)
def laws_tick_into(command_out, diagnostics_out, memory_out, x, y2, memory, M_drake, bias,
                   integrate_position, integrate_joints, period, margin_min,
                   locked_constants, shape_constants, geometry):
    """`laws_tick` on the tick's memory group (``memory``: TICK_INTEGRAL, ...), written
    out when the status is OK: the command and the diagnostics into ``command_out`` and
    ``diagnostics_out``, the next integral and shape memory into their places in
    ``memory_out`` (the branches left as they are; ``memory_out`` may be ``memory``:
    everything is read before anything is written). Each array a compiled call returns
    costs its dispatch about as much as a small map. Returns (status, margin)."""
    status, margin, next_integral, command, diagnostics, next_memory = laws_tick(
        x, y2, memory[TICK_INTEGRAL: TICK_SHAPE_MEMORY], memory[TICK_SHAPE_MEMORY:],
        M_drake, bias, integrate_position, integrate_joints, period, margin_min,
        locked_constants, shape_constants, geometry)
    if status != OK:
        return status, margin
    if (command.shape[0] != command_out.shape[0]
            or diagnostics.shape[0] != diagnostics_out.shape[0]
            or memory_out.shape[0] != memory.shape[0]):
        raise ValueError("laws_tick_into: an output is not the size of the command, the "
                         "diagnostics or the memory group")
    for e in range(command.shape[0]):
        command_out[e] = command[e]
    for e in range(diagnostics.shape[0]):
        diagnostics_out[e] = diagnostics[e]
    for e in range(3):
        memory_out[TICK_INTEGRAL + e] = next_integral[e]
    for e in range(next_memory.shape[0]):
        memory_out[TICK_SHAPE_MEMORY + e] = next_memory[e]
    return status, margin
