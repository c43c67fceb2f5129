"""ShapeController: the hybrid almost-global shape law (22)-(27), sampled and held."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    EventStatus, UnrestrictedUpdateEvent, WitnessFunctionDirection)

from drake_aerial.control import hybrid, shape_kernel
from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.hybrid_kernels import near_jump_set
from drake_aerial.control.layouts import (
    DIAGNOSTICS_XI_E, MEMORY_Q_REFERENCE, shape_constants_layout, shape_diagnostics_layout,
    shape_memory_layout)
from drake_aerial.control.shape import ShapeGains
from drake_aerial.math.so3 import TILT_MARGIN_MIN, check_tilt
from drake_aerial.model.geometry_kernels import geometry_constants
from drake_aerial.model.layouts import COMMAND_TAU0, command_layout
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.planning.flatness import FORCE_MARGIN_MIN, theorem1_singular
from drake_aerial.systems.caching import object_value_producer
from drake_aerial.systems.controller_system import ControllerSystem


@dataclass
class ShapeEvaluation:
    """One evaluation of the law (control.shape_kernel.shape_tick_on_model)."""
    command: np.ndarray       # u: model.layouts.command_layout
    diagnostics: np.ndarray   # the port: control.layouts.shape_diagnostics_layout
    memory: np.ndarray        # the law's memory after it: control.layouts.shape_memory_layout

    @property
    def xi_e(self) -> np.ndarray:
        return self.diagnostics[DIAGNOSTICS_XI_E: DIAGNOSTICS_XI_E + 3]

    @property
    def q_e(self) -> np.ndarray:
        """The lifted quaternion of R_e (its sign is the hybrid branch)."""
        return self.memory[MEMORY_Q_REFERENCE: MEMORY_Q_REFERENCE + 4]


class ShapeController(ControllerSystem):
    """Eq. (27) in r_f coordinates with the hybrid attitude error; outputs the command u.

    .. pydrake_system::

        name: ShapeController
        input_ports:
        - plant_state
        - y2_derivatives
        - F_d_derivatives
        output_ports:
        - u
        - shape_diagnostics

    R0,d comes from R0l,d and the locked controller's F_d through eq. (18); omega0,d and
    its rate come from the exact derivatives of F_d. The law is evaluated every
    ``config.control_period`` (and at each hybrid jump) and held, or continuously when
    the period is 0, as one compiled call (`control.shape_kernel`; the readable
    definitions are `control.shape`'s). ``u`` = (<F0, z1>, <F0, z1_perp>, tau0, tau_r),
    F0 from eq. (16) with the *desired* attitude (so R0,d F0 = F_d - m g).
    ``shape_diagnostics`` = (xi_e, branch (0 principal, 1 extended), margin_force,
    |omega_e|, r_f, r_f,d) at the last evaluation.

    State: the held command, the diagnostics, the law's memory (the lifted quaternion
    that carries the branch of xi_e, the branch of phi, the joint integral) and the
    jumps (time, |xi_e| before).
    A witness function fires when |xi_e| reaches pi + delta moving outward; its event
    applies the jump xi+ = xi- - 2 pi xi-/|xi-|.

    With ``within_bounds`` given (a function of the plant state and the reference COM
    position p_d; the closed loop passes ``simulation.divergence.within_bounds``), each
    tick (in the continuous mode, each step) first checks the plant state against the
    reference: outside the bounds it stops the simulation (``EventStatus.ReachedTermination``,
    message "diverged") instead of evaluating the law.
    """

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: ControllerConfig, initial_phi: float = 0.0,
                 compensated: bool = False, within_bounds=None,
                 force_feedforward: bool = True):
        super().__init__(controller_parameters=controller_parameters, config=config,
                         compensated=compensated, force_feedforward=force_feedforward)
        n = self._n
        self._within_bounds = within_bounds
        self._gains = ShapeGains.of(self._config, n)
        self._integrating = bool(np.any(self._gains.k_i_r > 0))
        p = controller_parameters
        config = self._config
        # The constants of the compiled law (control.shape_kernel.shape_tick).
        self._constants = shape_kernel.shape_constants(
            config, p, self._gains, FORCE_MARGIN_MIN, TILT_MARGIN_MIN)
        # The model's geometry, for the COM and its Jacobian (geometry_kernels.com_and_jacobian).
        self._geometry = geometry_constants(p, TILT_MARGIN_MIN)
        # Where the constants hold the model's weight m g.
        self._weight = shape_constants_layout(n).slice("gravity_force")
        command_size = command_layout(n).size
        diagnostics_size = shape_diagnostics_layout(n).size
        self._force = self.DeclareVectorInputPort("F_d_derivatives", 9)
        self._command = self.DeclareDiscreteState(command_size)
        self._diagnostics = self.DeclareDiscreteState(diagnostics_size)
        # What the law remembers between ticks, one group (one read and one write per
        # tick): the lifted quaternion that carries the branch of xi_e, the branch of phi
        # and the joint integral (used when ki_r > 0).
        self._memory = self.DeclareDiscreteState(shape_memory_layout(n).pack(
            q_reference=[1.0, 0.0, 0.0, 0.0], phi_branch=initial_phi,
            joint_integral=np.zeros(n)))
        # The jumps as text "time,|xi|;...": a C++ string value, which the simulator's
        # per-tick copy of the state clones without calling Python (a tuple would be
        # deep-copied by Python at every tick).
        self._jumps = self.DeclareAbstractState(AbstractValue.Make(""))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        if config.control_period > 0:
            # Sampled and held: the law runs once per control tick.
            self.DeclareStateOutputPort("u", self._command)
            self.DeclareStateOutputPort("shape_diagnostics", self._diagnostics)
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                config.control_period, 0.0, self._tick)
        else:
            # Continuous: the law runs whenever u is needed; the branches of xi_e and phi
            # follow the solution after every step.
            sources = {self.time_ticket(), self.xd_ticket(), self._state.ticket(),
                       self._y2.ticket(), self._force.ticket()}
            if self._wrench is not None:
                sources.add(self._wrench.ticket())
            self._evaluation = self.DeclareCacheEntry(
                description="shape_law", value_producer=object_value_producer(
                    lambda context: self.Evaluate(context)),
                prerequisites_of_calc=sources)
            self.DeclareVectorOutputPort(
                "u", command_size, lambda context, output: output.SetFromVector(
                    self._evaluation.Eval(context).command), prerequisites_of_calc=sources)
            self.DeclareVectorOutputPort(
                "shape_diagnostics", diagnostics_size, lambda context, output:
                output.SetFromVector(self._evaluation.Eval(context).diagnostics),
                prerequisites_of_calc=sources)
            self.DeclarePerStepUnrestrictedUpdateEvent(self._tick)
        self._witness = self.MakeWitnessFunction(
            "hybrid_attitude_jump", WitnessFunctionDirection.kNegativeThenNonNegative,
            self._guard, UnrestrictedUpdateEvent(self._jump))

    # ----- the law ---------------------------------------------------------------------
    def Evaluate(self, context, quaternion_reference=None, *,
                 integrate=False) -> ShapeEvaluation:
        """The law at the context's inputs, with the branch of the stored quaternion (or
        of ``quaternion_reference``): one compiled call (control.shape_kernel.shape_tick_on_model)
        on the plant's terms. With ``integrate`` the joint integral moves on a period."""
        return self._evaluate(context, self._state.Eval(context), quaternion_reference,
                              integrate)

    def _evaluate(self, context, x, quaternion_reference=None, integrate=False):
        # A writeable copy: the compiled call then sees one argument type in every event.
        memory = context.get_discrete_state().value(self._memory).copy()
        if quaternion_reference is not None:
            memory[MEMORY_Q_REFERENCE: MEMORY_Q_REFERENCE + 4] = quaternion_reference
        # MultibodyPlant's mass matrix and bias term; the COM and its Jacobian from the
        # model's geometry, inside the compiled call.
        constants = self._compensated_gravity(context, self._constants, self._weight)
        status, margin, command, diagnostics, memory = shape_kernel.shape_tick_on_model(
            x, self._y2.Eval(context), self._force.Eval(context),
            *self._decomposition.mass_matrix_and_bias(x), memory,
            integrate and self._integrating, constants, self._geometry)
        if status != shape_kernel.OK:
            self._raise_singular(status, margin, context.get_time())
        if self._wrench is not None:
            # The shape system's estimated external generalized force, cancelled.
            command[COMMAND_TAU0:] -= self._tau_hat(context)
        return ShapeEvaluation(command=command, diagnostics=diagnostics, memory=memory)

    def _raise_singular(self, status, margin, time):
        if status == shape_kernel.THEOREM1_SINGULAR:
            raise theorem1_singular(float(margin), time)
        check_tilt(float(margin), self._parameters.z1, time)

    def _store(self, state, evaluation: ShapeEvaluation) -> None:
        discrete = state.get_mutable_discrete_state()
        discrete.set_value(self._command, evaluation.command)
        discrete.set_value(self._diagnostics, evaluation.diagnostics)
        discrete.set_value(self._memory, evaluation.memory)

    # ----- events ----------------------------------------------------------------------
    def _initialize(self, context, state):
        # Start on the principal branch: the sign of w >= 0.
        self._store(state, self.Evaluate(context, np.array([1.0, 0.0, 0.0, 0.0])))

    def _tick(self, context, state):
        x = self._state.Eval(context)
        if self._within_bounds is not None and not self._within_bounds(
                x, self._y2.Eval(context)[:3]):  # p_d: y2_layout's first entries
            return EventStatus.ReachedTermination(self, "diverged")
        # Continuous mode: the step's end is where u was last computed (cached).
        evaluation = (self._evaluate(context, x, integrate=True)
                      if self._config.control_period > 0 else self._evaluation.Eval(context))
        self._store(state, evaluation)
        return None

    def _near_jump_set(self, context) -> bool:
        """False when the last tick's |xi_e| is too far from pi + delta to reach it
        before the next tick (sampled mode); the guard is constant until then."""
        if self._config.control_period <= 0:
            return True
        return near_jump_set(context.get_discrete_state().value(self._diagnostics),
                             self._config.delta, self._config.control_period)

    def _guard(self, context) -> float:
        if self._config.control_period <= 0:
            return hybrid.jump_guard(self._evaluation.Eval(context).xi_e, self._config.delta)
        return hybrid.jump_guard(self.Evaluate(context).xi_e, self._config.delta)

    def _jump(self, context, event, state):
        before = self.Evaluate(context)
        after = self.Evaluate(context, hybrid.jump(before.q_e))
        self._store(state, after)
        record_jump(context, state, self._jumps, before.xi_e)

    def DoGetWitnessFunctions(self, context):
        # Far from the jump set the guard cannot cross zero before the next tick: no
        # witness to evaluate in this step (the same events, without the guard's cost).
        return [self._witness] if self._near_jump_set(context) else []

    # ----- read-outs -------------------------------------------------------------------
    def memory_state_index(self):
        """The discrete-state group of what the law remembers between ticks: the lifted
        quaternion, the branch of phi and the joint integral."""
        return self._memory

    def jumps(self, context) -> tuple:
        """((time, |xi_e| just before), ...) of the hybrid jumps so far."""
        return recorded_jumps(context, self._jumps)


def record_jump(context, state, jumps, xi_e) -> None:
    """Appends (the context's time, |xi_e| just before) to the abstract state ``jumps``
    (a text: exact reprs, "time,norm;" per jump) in ``state``."""
    text = context.get_abstract_state(jumps).get_value()
    norm = math.sqrt(float(xi_e @ xi_e))
    state.get_mutable_abstract_state(jumps).set_value(
        f"{text}{context.get_time()!r},{norm!r};")


def recorded_jumps(context, jumps) -> tuple:
    """((time, |xi_e| just before), ...) of the abstract state ``jumps``."""
    text = context.get_abstract_state(jumps).get_value()
    return tuple(tuple(float(value) for value in jump.split(","))
                 for jump in text.split(";") if jump)
