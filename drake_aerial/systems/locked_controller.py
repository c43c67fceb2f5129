"""LockedController: the COM translation law, eq. (39)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.locked import clamp_integral, integral_rate, locked_force
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.math.jet import Jet
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.planning.trajectories import FLAT_ORDER
from drake_aerial.systems.caching import object_value_producer

_K = FLAT_ORDER + 1


def split_y2_derivatives(y2: np.ndarray, n: int):
    """(p_d (5x3), R0l,d jet, r_f,d (5xn)) from the FlatnessInverse's y2 port."""
    p_d = y2[: 3 * _K].reshape(_K, 3)
    R0l_d = Jet.from_derivatives(y2[3 * _K: 12 * _K].reshape(_K, 3, 3))
    r_f_d = y2[12 * _K:].reshape(_K, n)
    return p_d, R0l_d, r_f_d


class ControllerSystem(LeafSystem):
    """What both controllers share: their own (perturbed) model and the feedback ports
    ``plant_state`` and ``y2_derivatives``."""

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: ControllerConfig):
        super().__init__()
        self._parameters = controller_parameters.validate()
        n = controller_parameters.n
        self._n = n
        self._config = config.validate(n)
        self._decomposition = DynamicsDecomposition(make_plant(controller_parameters), n)
        self._layout = StateLayout(n)
        self._state = self.DeclareVectorInputPort("plant_state", 13 + 2 * n)
        self._y2 = self.DeclareVectorInputPort("y2_derivatives", (12 + n) * _K)


class LockedController(ControllerSystem):
    """F_d = m (-k_p p_e - k_v p_e_dot + p_d_ddot) on the system COM, with the first two
    time derivatives of F_d along the closed loop.

    .. pydrake_system::

        name: LockedController
        input_ports:
        - plant_state
        - y2_derivatives
        output_ports:
        - F_d_derivatives

    ``F_d_derivatives`` is (F_d, F_d_dot, F_d_ddot) in the world frame. The COM and the
    mass m come from the controller's own model (``controller_parameters``). With
    ``config.ki`` > 0 the discrete state integrates p_e every control period (clamped).
    """

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: ControllerConfig):
        super().__init__(controller_parameters=controller_parameters, config=config)
        self._sampled = config.control_period > 0
        if self._sampled:
            self._integral = self.DeclareDiscreteState(3)
            if np.any(np.asarray(config.ki) > 0):
                # Unrestricted, like the shape law's tick: every block's update at a tick
                # is computed from the same context (and shares its cached values)
                # before any is applied.
                self.DeclarePeriodicUnrestrictedUpdateEvent(
                    config.control_period, 0.0, self._integrate)
        else:
            self.DeclareContinuousState(3)  # the integral of p_e
        sources = {self.time_ticket(), self._state.ticket(), self._y2.ticket(),
                   self.xd_ticket(), self.xc_ticket()}
        # The COM error is read by the law and by the integral's update at the same tick.
        self._error = self.DeclareCacheEntry(
            description="com_error", value_producer=object_value_producer(self._calc_error),
            prerequisites_of_calc={self._state.ticket(), self._y2.ticket()})
        self._force = self.DeclareCacheEntry(
            description="F_d", value_producer=object_value_producer(self._calc),
            prerequisites_of_calc=sources)
        self.DeclareVectorOutputPort("F_d_derivatives", 9, self._calc_output,
                                     prerequisites_of_calc=sources)

    def _com_error(self, context):
        """(q, v, p, p_dot, p_d, R0l_d) at the context's inputs (cached)."""
        return self._error.Eval(context)

    def _calc_error(self, context):
        x = self._state.Eval(context)
        n = self._n
        q, v = x[: 7 + n], x[7 + n:]
        p, p_dot = self._decomposition.com_state(q, v)
        p_d, R0l_d, _ = split_y2_derivatives(self._y2.Eval(context), n)
        return q, v, p, p_dot, p_d, R0l_d

    def _calc(self, context) -> Jet:
        q, v, p, p_dot, p_d, R0l_d = self._com_error(context)
        R_WB = self._layout.rotation(q)
        config = self._config
        return locked_force(
            self._parameters, m=self._decomposition.m, kp=config.kp, kv=config.kv,
            p=p, p_dot=p_dot, R_WB=R_WB, w_WB_B=R_WB.T @ v[0:3], p_d=p_d, R0l_d=R0l_d,
            ki=config.ki, integral=self._integral_value(context),
            integral_limit=config.integral_limit, integral_zone=config.integral_zone,
            acceleration_limit=config.acceleration_limit, time=context.get_time())

    def _integral_value(self, context) -> np.ndarray:
        if self._sampled:
            return context.get_discrete_state(self._integral).value()
        return context.get_continuous_state_vector().CopyToVector()

    def DoCalcTimeDerivatives(self, context, derivatives):
        if self._sampled:
            return  # no continuous state: the integral is sampled
        _, _, p, _, p_d, _ = self._com_error(context)
        config = self._config
        derivatives.get_mutable_vector().SetFromVector(integral_rate(
            self._integral_value(context), p - p_d[0], np.asarray(config.ki, float),
            config.integral_limit, config.integral_zone))

    def _integrate(self, context, state):
        _, _, p, _, p_d, _ = self._com_error(context)
        config = self._config
        integral = context.get_discrete_state(self._integral).value()
        ki = np.asarray(config.ki, float)
        rate = integral_rate(integral, p - p_d[0], ki, config.integral_limit,
                             config.integral_zone)
        state.get_mutable_discrete_state(self._integral).set_value(clamp_integral(
            integral + config.control_period * rate, ki, config.integral_limit))

    def force(self, context) -> Jet:
        return self._force.Eval(context)

    def _calc_output(self, context, output: BasicVector):
        output.SetFromVector(self.force(context).derivatives().ravel())
