"""FusedController: the trajectory source, the flatness inverse and the cascade (39) ->
(27) as one Drake system with one periodic update per control tick."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    EventStatus, LeafSystem, UnrestrictedUpdateEvent, WitnessFunctionDirection)

from drake_aerial.control import hybrid
from drake_aerial.control.cascade_tick import CascadeTick
from drake_aerial.control.layouts import (
    DIAGNOSTICS_OMEGA_E_NORM, DIAGNOSTICS_XI_E, shape_diagnostics_layout,
    shape_memory_layout)
from drake_aerial.math.allocation import EXACT, STATUS_LAYOUT
from drake_aerial.model.layouts import command_layout
from drake_aerial.model.plant import StateLayout
from drake_aerial.systems.flatness_inverse import BRANCH_UPDATE_PERIOD
from drake_aerial.systems.shape_controller import (
    GUARD_WINDOW_MIN, GUARD_WINDOW_TICKS, ShapeEvaluation)


class FusedController(LeafSystem):
    """The block diagram's reference and controller blocks in one system.

    .. pydrake_system::

        name: FusedController
        input_ports:
        - plant_state
        - allocation_status (optional)
        output_ports:
        - u
        - shape_diagnostics
        - F_d_derivatives
        - y2_derivatives

    Its one periodic update, every ``config.control_period``, runs what the blocks'
    updates run at that tick, from the same context: y1,d(t) and Proposition 1, every
    BRANCH_UPDATE_PERIOD the branches of r1a and phi (Theorem 1), the locked law's
    integral (held while ``allocation_status`` is not EXACT, with ``anti_windup``), the
    divergence check (``within_bounds``) and the shape law, on the same kernels
    (`control.cascade_tick`). ``u`` and ``shape_diagnostics`` are held from the last
    tick; ``F_d_derivatives`` and ``y2_derivatives`` are computed from the context when
    read. The hybrid jump is the shape controller's: a witness function on |xi_e| near
    pi + delta, whose event applies xi+ = xi- - 2 pi xi-/|xi-|.

    Sampled laws only (control_period > 0), without the wrench observer's estimate.
    """

    def __init__(self, *, controller_parameters, config, flat_output, initial_r1a: float,
                 initial_phi: float, rest_offsets=(), anti_windup: bool = False,
                 within_bounds=None):
        super().__init__()
        n = controller_parameters.n
        self._config = config.validate(n)
        period = self._config.control_period
        if not period > 0:
            raise ValueError("the fused controller needs a control period > 0")
        self._cascade = CascadeTick(controller_parameters=controller_parameters,
                                    config=self._config, flat_output=flat_output,
                                    rest_offsets=rest_offsets)
        self._within_bounds = within_bounds
        self._state = self.DeclareVectorInputPort("plant_state", StateLayout(n).size)
        self._allocation_status = (
            self.DeclareVectorInputPort("allocation_status", STATUS_LAYOUT.size)
            if anti_windup else None)
        # The union of the blocks' states: the inverse's branches, the locked law's
        # integral, the shape law's held command, diagnostics, memory and jumps.
        self._branches = self.DeclareDiscreteState(np.array([initial_r1a, initial_phi]))
        self._integral = self.DeclareDiscreteState(3)
        self._command = self.DeclareDiscreteState(command_layout(n).size)
        self._diagnostics = self.DeclareDiscreteState(shape_diagnostics_layout(n).size)
        self._memory = self.DeclareDiscreteState(shape_memory_layout(n).pack(
            q_reference=[1.0, 0.0, 0.0, 0.0], phi_branch=initial_phi,
            joint_integral=np.zeros(n)))
        self._jumps = self.DeclareAbstractState(AbstractValue.Make(""))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        # The branch update folds into the tick when its period is a whole number of
        # control periods (1024 Hz: every 8th tick); otherwise it keeps its own event.
        ratio = BRANCH_UPDATE_PERIOD / period
        self._branch_every = (round(ratio) if ratio == round(ratio)
                              and round(ratio) * period == BRANCH_UPDATE_PERIOD else None)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._tick)
        if self._branch_every is None:
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                BRANCH_UPDATE_PERIOD, 0.0, self._update_branches)
        self.DeclareStateOutputPort("u", self._command)
        self.DeclareStateOutputPort("shape_diagnostics", self._diagnostics)
        sources = {self.time_ticket(), self.xd_ticket(), self._state.ticket()}
        self.DeclareVectorOutputPort(
            "F_d_derivatives", 9, lambda context, output: output.SetFromVector(
                self._evaluate_force(context)[1]), prerequisites_of_calc=sources)
        self.DeclareVectorOutputPort(
            "y2_derivatives", self._cascade.y2_layout.size,
            lambda context, output: output.SetFromVector(self._y2(context)),
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket()})
        self._witness = self.MakeWitnessFunction(
            "hybrid_attitude_jump", WitnessFunctionDirection.kNegativeThenNonNegative,
            self._guard, UnrestrictedUpdateEvent(self._jump))

    # ----- the cascade at a context ----------------------------------------------------
    def _y2(self, context) -> np.ndarray:
        return self._cascade.proposition1(
            context.get_time(), context.get_discrete_state().value(self._branches)[0])[0]

    def _evaluate_force(self, context):
        """(y2, F_d) at the context."""
        t = context.get_time()
        y2 = self._y2(context)
        F_d = self._cascade.locked(t, self._state.Eval(context), y2,
                                   context.get_discrete_state().value(self._integral).copy())
        return y2, F_d

    def Evaluate(self, context, quaternion_reference=None) -> ShapeEvaluation:
        """The shape law at the context, as ShapeController.Evaluate."""
        y2, F_d = self._evaluate_force(context)
        return self._shape(context, self._state.Eval(context), y2, F_d,
                           quaternion_reference)

    def _shape(self, context, x, y2, F_d, quaternion_reference=None, integrate=False):
        command, diagnostics, memory = self._cascade.shape(
            context.get_time(), x, y2, F_d,
            context.get_discrete_state().value(self._memory), quaternion_reference,
            integrate)
        return ShapeEvaluation(command=command, diagnostics=diagnostics, memory=memory)

    def _store(self, state, evaluation: ShapeEvaluation) -> None:
        discrete = state.get_mutable_discrete_state()
        discrete.set_value(self._command, evaluation.command)
        discrete.set_value(self._diagnostics, evaluation.diagnostics)
        discrete.set_value(self._memory, evaluation.memory)

    def _saturated(self, context) -> bool:
        return (self._allocation_status is not None and STATUS_LAYOUT.block(
            self._allocation_status.Eval(context), "status") != EXACT)

    # ----- events ------------------------------------------------------------------------
    def _initialize(self, context, state):
        self._store(state, self.Evaluate(context, np.array([1.0, 0.0, 0.0, 0.0])))

    def _tick(self, context, state):
        cascade = self._cascade
        t = context.get_time()
        discrete = context.get_discrete_state()
        branches = discrete.value(self._branches)
        y2 = cascade.proposition1(t, branches[0])[0]
        mutable = state.get_mutable_discrete_state()
        if self._branch_every is not None and round(
                t / self._config.control_period) % self._branch_every == 0:
            mutable.set_value(self._branches, cascade.branches(t, y2, branches[1]))
        x = self._state.Eval(context)
        integral = discrete.value(self._integral).copy()
        if cascade.integrating_position and not self._saturated(context):
            mutable.set_value(self._integral, cascade.integral_step(x, y2, integral.copy()))
        if self._within_bounds is not None and not self._within_bounds(x, y2[:3]):
            return EventStatus.ReachedTermination(self, "diverged")
        F_d = cascade.locked(t, x, y2, integral)
        self._store(state, self._shape(context, x, y2, F_d, integrate=True))
        return None

    def _update_branches(self, context, state):
        t = context.get_time()
        branches = context.get_discrete_state().value(self._branches)
        y2 = self._cascade.proposition1(t, branches[0])[0]
        state.get_mutable_discrete_state().set_value(
            self._branches, self._cascade.branches(t, y2, branches[1]))

    def _near_jump_set(self, context) -> bool:
        diagnostics = context.get_discrete_state().value(self._diagnostics)
        last = hybrid.jump_guard(diagnostics[DIAGNOSTICS_XI_E: DIAGNOSTICS_XI_E + 3],
                                 self._config.delta)
        window = (GUARD_WINDOW_TICKS * diagnostics[DIAGNOSTICS_OMEGA_E_NORM]
                  * self._config.control_period + GUARD_WINDOW_MIN)
        return last >= -window

    def _guard(self, context) -> float:
        return hybrid.jump_guard(self.Evaluate(context).xi_e, self._config.delta)

    def _jump(self, context, event, state):
        before = self.Evaluate(context)
        after = self.Evaluate(context, hybrid.jump(before.q_e))
        self._store(state, after)
        jumps = context.get_abstract_state(self._jumps).get_value()
        norm = math.sqrt(float(before.xi_e @ before.xi_e))
        state.get_mutable_abstract_state(self._jumps).set_value(
            f"{jumps}{context.get_time()!r},{norm!r};")

    def DoGetWitnessFunctions(self, context):
        return [self._witness] if self._near_jump_set(context) else []

    # ----- read-outs ---------------------------------------------------------------------
    def memory_state_index(self):
        """The discrete-state group of the shape law's memory."""
        return self._memory

    def jumps(self, context) -> tuple:
        """((time, |xi_e| just before), ...) of the hybrid jumps so far."""
        text = context.get_abstract_state(self._jumps).get_value()
        return tuple(tuple(float(value) for value in jump.split(","))
                     for jump in text.split(";") if jump)


__all__ = ["FusedController"]
