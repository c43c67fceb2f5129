"""FusedController: the trajectory source, the flatness inverse and the cascade (39) ->
(27) as one Drake system with one periodic update per control tick."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    EventStatus, LeafSystem, UnrestrictedUpdateEvent, WitnessFunctionDirection)

from drake_aerial.control import hybrid
from drake_aerial.control.cascade_kernel import (
    TICK_BRANCHES, TICK_INTEGRAL, TICK_SHAPE_MEMORY)
from drake_aerial.control.cascade_tick import CascadeTick
from drake_aerial.control.hybrid_kernels import near_jump_set
from drake_aerial.control.layouts import (
    MEMORY_Q_REFERENCE, shape_diagnostics_layout, shape_memory_layout)
from drake_aerial.math.allocation import EXACT, STATUS_LAYOUT
from drake_aerial.model.layouts import command_layout
from drake_aerial.model.plant import StateLayout
from drake_aerial.systems.flatness_inverse import BRANCH_UPDATE_PERIOD
from drake_aerial.systems.shape_controller import (
    ShapeEvaluation, record_jump, recorded_jumps)
from drake_aerial.validation import BadInputError


#: Where the memory group holds the inverse's branches (r1a, phi), the locked law's
#: integral and the shape law's memory (control.layouts.shape_memory_layout), as
#: control.cascade_kernel lays it out.
R1A, PHI = TICK_BRANCHES, TICK_BRANCHES + 1
BRANCHES = slice(TICK_BRANCHES, TICK_INTEGRAL)
INTEGRAL = slice(TICK_INTEGRAL, TICK_SHAPE_MEMORY)
SHAPE_MEMORY = slice(TICK_SHAPE_MEMORY, None)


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

    ``flat_output`` is the trajectory source's compiled call (t -> y1,d); with ``screw``
    (`FlatOutputTrajectorySource.screw_arguments`), the tick evaluates the screw inside
    its own compiled call of the reference instead (the same numbers).

    Sampled laws only (control_period > 0), without the wrench observer's estimate.
    """

    def __init__(self, *, controller_parameters, config, flat_output, initial_r1a: float,
                 initial_phi: float, rest_offsets=(), anti_windup: bool = False,
                 within_bounds=None, screw=None):
        super().__init__()
        n = controller_parameters.n
        self._config = config.validate(n)
        period = self._config.control_period
        if not period > 0:
            raise BadInputError(f"controller.control_period={period!r}: the fused "
                                "controller needs a control period > 0")
        self._cascade = CascadeTick(controller_parameters=controller_parameters,
                                    config=self._config, flat_output=flat_output,
                                    screw=screw, rest_offsets=rest_offsets)
        self._within_bounds = within_bounds
        self._state = self.DeclareVectorInputPort("plant_state", StateLayout(n).size)
        self._allocation_status = (
            self.DeclareVectorInputPort("allocation_status", STATUS_LAYOUT.size)
            if anti_windup else None)
        # The union of the blocks' states: the held command and diagnostics (the ports),
        # and in one group (one read and one write per tick) the inverse's branches of
        # r1a and phi, the locked law's integral and the shape law's memory; the jumps.
        self._command = self.DeclareDiscreteState(command_layout(n).size)
        self._diagnostics = self.DeclareDiscreteState(shape_diagnostics_layout(n).size)
        self._memory = self.DeclareDiscreteState(np.concatenate([
            [initial_r1a, initial_phi], np.zeros(3), shape_memory_layout(n).pack(
                q_reference=[1.0, 0.0, 0.0, 0.0], phi_branch=initial_phi,
                joint_integral=np.zeros(n))]))
        self._jumps = self.DeclareAbstractState(AbstractValue.Make(""))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        # The branch update folds into the tick when the control period is a power of two
        # no longer than the branch period (1024 Hz: every 8th tick): then Drake's event
        # times k * period and j * BRANCH_UPDATE_PERIOD are exact and meet at every
        # (BRANCH_UPDATE_PERIOD / period)-th tick. Otherwise it keeps its own event.
        self._branch_every = (round(BRANCH_UPDATE_PERIOD / period)
                              if math.frexp(period)[0] == 0.5
                              and period <= BRANCH_UPDATE_PERIOD else None)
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
    def _memory_of(self, context) -> np.ndarray:
        """A writeable copy of the memory group: [r1a, phi, integral (3), shape memory]."""
        return context.get_discrete_state().value(self._memory).copy()

    def _y2(self, context) -> np.ndarray:
        return self._cascade.proposition1(context.get_time(),
                                          self._memory_of(context)[R1A])[0]

    def _evaluate_force(self, context):
        """F_d at the context (the port; not read in the closed loop)."""
        memory = self._memory_of(context)
        t = context.get_time()
        y2 = self._cascade.proposition1(t, memory[R1A])[0]
        return y2, self._cascade.locked(t, self._state.Eval(context), y2, memory[INTEGRAL])

    def Evaluate(self, context, quaternion_reference=None) -> ShapeEvaluation:
        """The shape law at the context, as ShapeController.Evaluate (no integration)."""
        memory = self._memory_of(context)
        t = context.get_time()
        y2 = self._cascade.proposition1(t, memory[R1A])[0]
        shape_memory = memory[SHAPE_MEMORY].copy()
        if quaternion_reference is not None:
            shape_memory[MEMORY_Q_REFERENCE: MEMORY_Q_REFERENCE + 4] = quaternion_reference
        _, command, diagnostics, shape_memory = self._cascade.laws(
            t, self._state.Eval(context), y2, memory[INTEGRAL], shape_memory)
        return ShapeEvaluation(command=command.copy(), diagnostics=diagnostics.copy(),
                               memory=shape_memory.copy())

    def _store(self, context, state, evaluation: ShapeEvaluation) -> None:
        """The shape law's evaluation in ``state`` (the rest of the memory as the other
        events at this time leave it)."""
        memory = state.get_discrete_state().value(self._memory).copy()
        memory[SHAPE_MEMORY] = evaluation.memory
        discrete = state.get_mutable_discrete_state()
        discrete.set_value(self._command, evaluation.command)
        discrete.set_value(self._diagnostics, evaluation.diagnostics)
        discrete.set_value(self._memory, memory)

    def _saturated(self, context) -> bool:
        return (self._allocation_status is not None and STATUS_LAYOUT.block(
            self._allocation_status.Eval(context), "status") != EXACT)

    # ----- events ------------------------------------------------------------------------
    def _initialize(self, context, state):
        self._store(context, state, self.Evaluate(context, np.array([1.0, 0.0, 0.0, 0.0])))

    def _tick(self, context, state):
        """What the blocks' updates compute at a tick, from the same context: the
        branches (every BRANCH_UPDATE_PERIOD), the integral, the divergence check, the
        shape law."""
        cascade = self._cascade
        t = context.get_time()
        memory = context.get_discrete_state().value(self._memory).copy()
        branch_tick = (self._branch_every is not None and round(
            t / self._config.control_period) % self._branch_every == 0)
        y2, phi = cascade.reference_tick(t, memory[R1A], memory[PHI], branch_tick)
        # The group as the other events at this time left it: the context's, or the
        # branch update's when it has its own event. Every entry of ``memory`` below is
        # read before the same entry of ``next_memory`` is written.
        if self._branch_every is None:
            next_memory = state.get_discrete_state().value(self._memory).copy()
        else:
            next_memory = memory
            if branch_tick:
                next_memory[R1A], next_memory[PHI] = y2[cascade.r1a_index], phi
        x = self._state.Eval(context)
        integrate_position = not self._saturated(context)
        discrete = state.get_mutable_discrete_state()
        if self._within_bounds is not None and not self._within_bounds(x, y2[:3]):
            if integrate_position and cascade.integrating_position:
                next_memory[INTEGRAL] = cascade.integral_step(x, y2, memory[INTEGRAL])
            discrete.set_value(self._memory, next_memory)
            return EventStatus.ReachedTermination(self, "diverged")
        command, diagnostics = cascade.laws_at(
            t, x, y2, memory, integrate_position and cascade.integrating_position,
            cascade.integrating_joints, next_memory)
        discrete.set_value(self._command, command)
        discrete.set_value(self._diagnostics, diagnostics)
        discrete.set_value(self._memory, next_memory)
        return None

    def _update_branches(self, context, state):
        t = context.get_time()
        memory = self._memory_of(context)
        y2 = self._cascade.proposition1(t, memory[R1A])[0]
        next_memory = state.get_discrete_state().value(self._memory).copy()
        next_memory[BRANCHES] = self._cascade.branches(t, y2, memory[PHI])
        state.get_mutable_discrete_state().set_value(self._memory, next_memory)

    def _guard(self, context) -> float:
        return hybrid.jump_guard(self.Evaluate(context).xi_e, self._config.delta)

    def _jump(self, context, event, state):
        before = self.Evaluate(context)
        after = self.Evaluate(context, hybrid.jump(before.q_e))
        self._store(context, state, after)
        record_jump(context, state, self._jumps, before.xi_e)

    def DoGetWitnessFunctions(self, context):
        # Asked after every unrestricted update (every tick): the guard only near the set.
        return [self._witness] if near_jump_set(
            context.get_discrete_state().value(self._diagnostics), self._config.delta,
            self._config.control_period) else []

    # ----- read-outs ---------------------------------------------------------------------
    def state_groups(self) -> tuple:
        """The discrete-state groups a tick writes: the command, the diagnostics and the
        memory (`memory_state_index`)."""
        return self._command, self._diagnostics, self._memory

    def memory_state_index(self):
        """The discrete-state group of the memory: [r1a, phi] (the inverse's branches),
        the locked law's integral (3) and the shape law's memory from SHAPE_MEMORY on."""
        return self._memory

    def jumps(self, context) -> tuple:
        """((time, |xi_e| just before), ...) of the hybrid jumps so far."""
        return recorded_jumps(context, self._jumps)


__all__ = ["FusedController"]
