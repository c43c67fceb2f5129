"""The paper's cascade at one time, as the block diagram computes it: y1,d(t) ->
Proposition 1 (y2,d) -> [Theorem 1's phi, on a branch tick] -> the locked law (39) and
its integral -> the shape law (27). Pure calls of the blocks' own compiled kernels
(planning.flatness_kernels, control.locked_kernel, control.shape_kernel), with the same
arguments in the same order, so that the numbers are the blocks' to the bit; the fused
controller (systems.fused_controller) is its Drake wrapper.
"""

from __future__ import annotations

import numpy as np

from drake_aerial.control import cascade_kernel, locked_kernel, shape_kernel
from drake_aerial.control.layouts import shape_diagnostics_layout
from drake_aerial.control.shape import ShapeGains
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.math.so3 import TILT_MARGIN_MIN, check_tilt
from drake_aerial.model.geometry_kernels import geometry_constants
from drake_aerial.model.layouts import command_layout
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import make_plant
from drake_aerial.planning import flatness_kernels
from drake_aerial.planning.flatness import FORCE_MARGIN_MIN, theorem1_singular
from drake_aerial.planning.layouts import y1_layout, y2_layout


class CascadeTick:
    """The constants of the flatness inverse, the locked and the shape law of one
    controller model, and the cascade's steps on them.

    ``flat_output``: t -> the packed y1,d derivatives (the trajectory source's compiled
    call, `trajectory_source.compiled_flat_output`); ``screw``: when the flat output is
    the screw's, its kernel's arguments (`FlatOutputTrajectorySource.screw_arguments`),
    for a tick's reference as one compiled call; ``rest_offsets``: the branches of
    r2..rn (`planning.branches`)."""

    def __init__(self, *, controller_parameters: AerialManipulatorParameters, config,
                 flat_output, screw=None, rest_offsets=()):
        p = controller_parameters.validate()
        n = p.n
        self.n = n
        self.parameters = p
        self.config = config
        self.flat_output = flat_output
        self.screw = screw
        self.rest_offsets = np.zeros(n - 1)
        if len(rest_offsets):
            self.rest_offsets[:] = np.asarray(rest_offsets, dtype=float)
        self.decomposition = DynamicsDecomposition(make_plant(p), n)
        # The geometry of the model (the same constants every block builds).
        self.geometry = geometry_constants(p, TILT_MARGIN_MIN)
        self.y1_layout, self.y2_layout = y1_layout(n), y2_layout(n)
        self.r1a_index = self.y2_layout.slice("r_f").start
        # The views layout.block takes of y1 (its slices, in its shapes).
        self._y1_blocks = [(self.y1_layout.slice(name), self.y1_layout.block(
            np.zeros(self.y1_layout.size), name, shape).shape)
            for name, shape in (("R_WE", (3, 3)), ("p_WE", None), ("r_rest", None))]
        # Theorem 1's (the flatness inverse's).
        self.z1 = np.asarray(p.z1, float)
        self.z1_perp = np.asarray(p.z1_perp, float)
        self.gravity_force = np.array([0.0, 0.0, -p.total_mass * p.gravity])
        # The locked law's.
        self.locked_constants = locked_kernel.locked_constants(
            config, p, self.decomposition.m, FORCE_MARGIN_MIN)
        self.integrating_position = bool(np.any(np.asarray(config.ki) > 0))
        # The shape law's.
        gains = ShapeGains.of(config, n)
        self.integrating_joints = bool(np.any(gains.k_i_r > 0))
        self.shape_constants = shape_kernel.shape_constants(
            config, p, gains, FORCE_MARGIN_MIN, TILT_MARGIN_MIN)
        # What `reference_tick` and `laws_at` return: work arrays the compiled calls
        # write into.
        self._y2_out = np.zeros(self.y2_layout.size)
        self._command_out = np.zeros(command_layout(n).size)
        self._diagnostics_out = np.zeros(shape_diagnostics_layout(n).size)

    # ----- the reference -------------------------------------------------------------
    def proposition1(self, t: float, r1a_branch: float):
        """y1,d(t) and Proposition 1 on it: (y2 port, tilt); the flatness inverse's tilt
        check."""
        (R, R_shape), (p, p_shape), (r, r_shape) = self._y1_blocks
        y1 = self.flat_output(t)
        y2, _, _, margin = flatness_kernels.proposition1(
            y1[R].reshape(R_shape), y1[p].reshape(p_shape), y1[r].reshape(r_shape),
            self.geometry, r1a_branch, self.rest_offsets)
        if margin < TILT_MARGIN_MIN:
            check_tilt(float(margin), self.parameters.z1, t)
        return y2, margin

    def reference_tick(self, t: float, r1a_branch: float, phi_branch: float,
                       branch_tick: bool):
        """A tick's reference: (y2 with R0l and r1a only to the order the laws and Theorem
        1 read (`flatness_kernels.proposition1_for_laws`; zeros above), on a
        ``branch_tick`` the new phi of `branches`, else None), as one compiled call
        (`flatness_kernels.reference_for_laws`) with the same checks in the same order
        (the tilt, then Theorem 1's margin); with ``screw``, the flat output inside that
        call (`flatness_kernels.screw_reference_for_laws`, the same bits). y2 is a work
        array that the next call overwrites; r1a's branch is its value at r1a_index."""
        p = self.parameters
        if self.screw is not None:
            tilt, force_margin, phi = flatness_kernels.screw_reference_for_laws(
                t, *self.screw, self.geometry, r1a_branch, self.rest_offsets, self._y2_out,
                branch_tick, TILT_MARGIN_MIN, p.total_mass, self.z1, self.z1_perp,
                self.gravity_force, phi_branch, FORCE_MARGIN_MIN)
        else:
            tilt, force_margin, phi = flatness_kernels.reference_for_laws(
                self.flat_output(t), self.geometry, r1a_branch, self.rest_offsets,
                self._y2_out, branch_tick, TILT_MARGIN_MIN, p.total_mass, self.z1,
                self.z1_perp, self.gravity_force, phi_branch, FORCE_MARGIN_MIN)
        if tilt < TILT_MARGIN_MIN:
            check_tilt(float(tilt), p.z1, t)
        if force_margin < FORCE_MARGIN_MIN:
            raise theorem1_singular(float(force_margin), t)
        return self._y2_out, (phi if branch_tick else None)

    def branches(self, t: float, y2: np.ndarray, phi_branch: float) -> list:
        """The flatness inverse's branch update: [r1a, phi] from Theorem 1 on y2."""
        p = self.parameters
        result = flatness_kernels.theorem1(
            y2, p.n, p.total_mass, self.z1, self.z1_perp, self.gravity_force, phi_branch,
            FORCE_MARGIN_MIN)
        if result[-1] < FORCE_MARGIN_MIN:
            raise theorem1_singular(float(result[-1]), t)
        return [y2[self.r1a_index], result[1][0]]

    # ----- the laws ------------------------------------------------------------------
    def laws(self, t: float, x: np.ndarray, y2: np.ndarray, integral: np.ndarray,
             memory: np.ndarray, *, integrate: bool = False, hold_integral: bool = False):
        """(the locked law's integral one period on, command, diagnostics, the shape
        law's memory after): the locked law (39) and the shape law (27) with the
        memory's branch as one compiled call (`laws_at`); with ``integrate`` both
        integrals move on one control period, as at a tick (the locked law's not with
        ``hold_integral``: anti-windup). The blocks' checks: a singular locked or shape
        law raises. The command and diagnostics are work arrays that the next call
        overwrites: copy what is kept."""
        group = np.concatenate((np.zeros(cascade_kernel.TICK_INTEGRAL), integral, memory))
        command, diagnostics = self.laws_at(
            t, x, y2, group, integrate and self.integrating_position and not hold_integral,
            integrate and self.integrating_joints, group)
        return (group[cascade_kernel.TICK_INTEGRAL: cascade_kernel.TICK_SHAPE_MEMORY],
                command, diagnostics, group[cascade_kernel.TICK_SHAPE_MEMORY:])

    def laws_at(self, t, x, y2, memory, integrate_position: bool, integrate_joints: bool,
                memory_out):
        """A tick's laws on the fused controller's memory group ``memory``
        (`cascade_kernel.TICK_INTEGRAL`, ...): (command, diagnostics), the next integral
        and shape memory written into ``memory_out`` (which may be ``memory``), with the
        two integrals' moves given (``integrate_position``: `integrating_position` and not
        held; ``integrate_joints``: `integrating_joints`). MultibodyPlant's mass matrix
        and bias term at x come from the model's plant (mass_matrix_and_bias)."""
        status, margin = cascade_kernel.laws_tick_into(
            self._command_out, self._diagnostics_out, memory_out, x, y2, memory,
            *self.decomposition.mass_matrix_and_bias(x), integrate_position,
            integrate_joints, self.config.control_period, FORCE_MARGIN_MIN,
            self.locked_constants, self.shape_constants, self.geometry)
        if status != shape_kernel.OK:
            if status in (cascade_kernel.LOCKED_SINGULAR, shape_kernel.THEOREM1_SINGULAR):
                raise theorem1_singular(float(margin), t)
            check_tilt(float(margin), self.parameters.z1, t)
        return self._command_out, self._diagnostics_out

    def locked(self, t: float, x: np.ndarray, y2: np.ndarray, integral: np.ndarray):
        """F_d with its two derivatives, flattened (9,): the locked law (39) alone."""
        F_d, margin, _ = locked_kernel.locked_tick(
            x, y2, integral.copy(), self.locked_constants, self.geometry)
        if margin < FORCE_MARGIN_MIN:
            raise theorem1_singular(float(margin), t)
        return F_d.ravel()

    def integral_step(self, x: np.ndarray, y2: np.ndarray, integral: np.ndarray):
        """The locked law's integral one control period on, alone."""
        return locked_kernel.integral_step(
            x, y2, integral.copy(), self.locked_constants, self.geometry,
            self.config.control_period)[1]


__all__ = ["CascadeTick"]
