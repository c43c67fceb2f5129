"""ShapeController: the hybrid almost-global shape law (22)-(27), sampled and held."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import UnrestrictedUpdateEvent, WitnessFunctionDirection

from drake_aerial.control import hybrid
from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.shape import (
    DesiredAttitude, ShapeGains, ShapeLaw, desired_attitude, limit_rates, shape_law)
from drake_aerial.math.jet import Jet
from drake_aerial.math.so3 import lemma1_decompose
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.systems.caching import object_value_producer
from drake_aerial.systems.locked_controller import ControllerSystem, split_y2_derivatives


@dataclass
class ShapeEvaluation:
    law: ShapeLaw
    desired: DesiredAttitude
    q_e: np.ndarray
    phi: float
    command: np.ndarray   # (<F0, z1>, <F0, z1_perp>, tau0, tau_r)
    r_f_d: np.ndarray     # r_f,d at the evaluation's time


def diagnostics_size(n: int) -> int:
    return 6 + 2 * n


#: The guard is evaluated exactly only when the last tick's |xi_e| is within
#: GUARD_WINDOW_TICKS * |omega_e| * h + GUARD_WINDOW_MIN of pi + delta; |xi_e| cannot move
#: faster than |omega_e| (d|xi|/dt = <xi/|xi|, J_a(xi) omega_e> = <xi/|xi|, omega_e>).
GUARD_WINDOW_TICKS = 10.0
GUARD_WINDOW_MIN = 1e-2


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
        - attitude_error

    R0,d comes from R0l,d and the locked controller's F_d through eq. (18); omega0,d and
    its rate come from the exact derivatives of F_d. The law is evaluated every
    ``config.control_period`` (and at each hybrid jump) and held, or continuously when
    the period is 0: ``u`` =
    (<F0, z1>, <F0, z1_perp>, tau0, tau_r), F0 from eq. (16) with the *desired* attitude
    (so R0,d F0 = F_d - m g). ``attitude_error`` = (xi_e, branch (0 principal,
    1 extended), margin_force, |omega_e|, r_f, r_f,d) at the last evaluation.

    State: the held command, the lifted quaternion that carries the branch of xi_e, the
    branch of phi, the diagnostics, and the list of jumps (time, |xi_e| before).
    A witness function fires when |xi_e| reaches pi + delta moving outward; its event
    applies the jump xi+ = xi- - 2 pi xi-/|xi-| (DESIGN.md section 5).
    """

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: ControllerConfig, initial_phi: float = 0.0):
        super().__init__(controller_parameters=controller_parameters, config=config)
        n = self._n
        self._gains = ShapeGains.of(self._config, n)
        self._force = self.DeclareVectorInputPort("F_d_derivatives", 9)
        self._command = self.DeclareDiscreteState(5 + n)
        self._quaternion = self.DeclareDiscreteState(np.array([1.0, 0.0, 0.0, 0.0]))
        self._phi = self.DeclareDiscreteState(np.array([initial_phi]))
        self._diagnostics = self.DeclareDiscreteState(diagnostics_size(n))
        self._joint_integral = self.DeclareDiscreteState(n)  # used when ki_r > 0
        self._jumps = self.DeclareAbstractState(AbstractValue.Make(()))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        if config.control_period > 0:
            # Sampled and held: the law runs once per control tick.
            self.DeclareStateOutputPort("u", self._command)
            self.DeclareStateOutputPort("attitude_error", self._diagnostics)
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                config.control_period, 0.0, self._tick)
        else:
            # Continuous: the law runs whenever u is needed; the branches of xi_e and phi
            # follow the solution after every step.
            sources = {self.time_ticket(), self.xd_ticket(), self._state.ticket(),
                       self._y2.ticket(), self._force.ticket()}
            self._evaluation = self.DeclareCacheEntry(
                description="shape_law", value_producer=object_value_producer(
                    lambda context: self.Evaluate(context)),
                prerequisites_of_calc=sources)
            self.DeclareVectorOutputPort(
                "u", 5 + n, lambda context, output: output.SetFromVector(
                    self._evaluation.Eval(context).command), prerequisites_of_calc=sources)
            self.DeclareVectorOutputPort(
                "attitude_error", diagnostics_size(n), lambda context, output:
                output.SetFromVector(self._diagnostics_of(self._evaluation.Eval(
                    context))), prerequisites_of_calc=sources)
            self.DeclarePerStepUnrestrictedUpdateEvent(self._tick)
        self._witness = self.MakeWitnessFunction(
            "hybrid_attitude_jump", WitnessFunctionDirection.kNegativeThenNonNegative,
            self._guard, UnrestrictedUpdateEvent(self._jump))

    # ----- the law ---------------------------------------------------------------------
    def Evaluate(self, context, quaternion_reference=None) -> ShapeEvaluation:
        """The law at the context's inputs, with the branch of the stored quaternion."""
        n = self._n
        x = self._state.Eval(context)
        q, v = x[: 7 + n], x[7 + n:]
        time = context.get_time()
        _, R0l_d, r_f_d = split_y2_derivatives(self._y2.Eval(context), n)
        F_d = Jet.from_derivatives(self._force.Eval(context).reshape(3, 3))
        config = self._config
        desired = limit_rates(desired_attitude(self._parameters, R0l_d, F_d, time=time),
                              config.desired_rate_limit, config.desired_acceleration_limit)
        d = self._decomposition.evaluate(q, v)
        phi_branch = context.get_discrete_state(self._phi).value()[0]
        _, phi = lemma1_decompose(d.R_WB, self._parameters.z1, theta_branch=phi_branch)
        if quaternion_reference is None:
            quaternion_reference = context.get_discrete_state(self._quaternion).value()
        q_e = hybrid.lifted_quaternion(desired.R0_d.T @ d.R_WB, quaternion_reference)
        base = desired.base
        integral = None
        if np.any(self._gains.k_i_r > 0):
            integral = context.get_discrete_state(self._joint_integral).value()
        law = shape_law(self._parameters, self._config, d, r=x[7: 7 + n], rdot=x[13 + n:],
                        phi=phi, q_e=q_e, desired=desired, r_f_d=r_f_d[:3], F0_B=base.F0_B.value,
                        joint_integral=integral, gains=self._gains)
        command = np.concatenate([[float(base.F0_z1.value), float(base.F0_z1perp.value)],
                                  law.tau0, law.tau_r])
        return ShapeEvaluation(law=law, desired=desired, q_e=q_e, phi=phi, command=command,
                               r_f_d=r_f_d[0])

    def _diagnostics_of(self, evaluation: ShapeEvaluation) -> np.ndarray:
        law = evaluation.law
        return np.concatenate([
            law.xi_e, [float(hybrid.is_extended(evaluation.q_e)),
                       evaluation.desired.base.margin_force,
                       float(np.linalg.norm(law.mu_f_e[:3]))], law.r_f, evaluation.r_f_d])

    def _store(self, context, state, evaluation: ShapeEvaluation) -> None:
        state.get_mutable_discrete_state(self._command).set_value(evaluation.command)
        state.get_mutable_discrete_state(self._quaternion).set_value(evaluation.q_e)
        state.get_mutable_discrete_state(self._phi).set_value([evaluation.phi])
        state.get_mutable_discrete_state(self._diagnostics).set_value(
            self._diagnostics_of(evaluation))

    # ----- events ----------------------------------------------------------------------
    def _initialize(self, context, state):
        # Start on the principal branch: the sign of w >= 0.
        self._store(context, state, self.Evaluate(context, np.array([1.0, 0, 0, 0])))

    def _tick(self, context, state):
        # Continuous mode: the step's end is where u was last computed (cached).
        evaluation = (self.Evaluate(context) if self._config.control_period > 0
                      else self._evaluation.Eval(context))
        self._store(context, state, evaluation)
        k_i_r = self._gains.k_i_r
        if np.any(k_i_r > 0):
            integral = context.get_discrete_state(self._joint_integral).value()
            integral = integral + self._config.control_period * evaluation.law.gamma_e[3:]
            bound = self._config.joint_integral_limit / np.where(k_i_r > 0, k_i_r, 1.0)
            state.get_mutable_discrete_state(self._joint_integral).set_value(
                np.clip(integral, -bound, bound))

    def _guard(self, context) -> float:
        if self._config.control_period <= 0:
            return hybrid.jump_guard(self._evaluation.Eval(context).law.xi_e,
                                     self._config.delta)
        diagnostics = context.get_discrete_state(self._diagnostics).value()
        last = hybrid.jump_guard(diagnostics[:3], self._config.delta)
        window = (GUARD_WINDOW_TICKS * diagnostics[5] * self._config.control_period
                  + GUARD_WINDOW_MIN)
        if last < -window:
            # Far from the jump set: the guard cannot reach zero before the next tick.
            return last
        return hybrid.jump_guard(self.Evaluate(context).law.xi_e, self._config.delta)

    def _jump(self, context, event, state):
        before = self.Evaluate(context)
        after = self.Evaluate(context, hybrid.jump(before.q_e))
        self._store(context, state, after)
        jumps = context.get_abstract_state(self._jumps).get_value()
        norm = math.sqrt(float(before.law.xi_e @ before.law.xi_e))
        state.get_mutable_abstract_state(self._jumps).set_value(
            jumps + ((context.get_time(), norm),))

    def DoGetWitnessFunctions(self, context):
        return [self._witness]

    # ----- read-outs -------------------------------------------------------------------
    def jumps(self, context) -> tuple:
        """((time, |xi_e| just before), ...) of the hybrid jumps so far."""
        return context.get_abstract_state(self._jumps).get_value()
