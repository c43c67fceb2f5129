"""LockedController: the COM translation law, eq. (39)."""

from __future__ import annotations

import numpy as np

from drake_aerial.control import locked_kernel
from drake_aerial.math.allocation import EXACT, STATUS_LAYOUT
from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.layouts import LOCKED_CONSTANTS
from drake_aerial.math.jet import Jet
from drake_aerial.math.so3 import TILT_MARGIN_MIN
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.geometry_kernels import geometry_constants
from drake_aerial.planning.flatness import FORCE_MARGIN_MIN, theorem1_singular
from drake_aerial.systems.controller_system import ControllerSystem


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
    With ``anti_windup`` (a rotor platform) the input port ``allocation_status``
    (RotorAllocation's ``status``) exists, and the integral is held while the allocation
    is outside the thrust envelope (status not EXACT): conditional integration, so that
    the error the rotors cannot correct does not wind the integral up.
    The law is one compiled call per tick (`control.locked_kernel`; the readable
    definition is `control.locked.locked_force`).
    """

    def __new__(cls, *, controller_parameters=None, config=None, compensated=False,
                anti_windup=False, force_feedforward=True):
        # With a continuous integral the system has time derivatives; only then does it
        # override DoCalcTimeDerivatives, which the simulator would otherwise call (in
        # Python) at every derivative evaluation.
        if cls is LockedController and config is not None and config.control_period <= 0:
            cls = _ContinuousLockedController
        return super().__new__(cls)

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: ControllerConfig, compensated: bool = False,
                 anti_windup: bool = False, force_feedforward: bool = True):
        super().__init__(controller_parameters=controller_parameters, config=config,
                         compensated=compensated, force_feedforward=force_feedforward)
        # Read by the integral's update only: F_d does not depend on it (no feedthrough).
        self._allocation_status = (
            self.DeclareVectorInputPort("allocation_status", STATUS_LAYOUT.size)
            if anti_windup else None)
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
        if self._wrench is not None:
            sources.add(self._wrench.ticket())
        p = controller_parameters
        # The constants of the compiled law (control.locked_kernel.locked_tick).
        self._constants = locked_kernel.locked_constants(
            self._config, p, self._decomposition.m, FORCE_MARGIN_MIN)
        self._geometry = geometry_constants(p, TILT_MARGIN_MIN)
        # Where the constants hold the weight m g and the gravity vector g.
        self._weight = LOCKED_CONSTANTS.slice("gravity_force")
        self._gravity = LOCKED_CONSTANTS.slice("g_W")
        # F_d with its derivatives and the integral's rate: one compiled call per tick,
        # held in the output port's own cache.
        self.DeclareVectorOutputPort("F_d_derivatives", 9, self._calc_output,
                                     prerequisites_of_calc=sources)

    def _calc(self, context):
        """(F_d derivatives flattened, the integral's rate) at the context; the COM comes
        from the model's geometry (geometry_kernels.com_state, checked against the
        plant)."""
        constants = self._compensated_gravity(
            context, self._constants, self._weight, self._gravity, self._decomposition.m)
        F_d, margin, z_dot = locked_kernel.locked_tick(
            self._state.Eval(context), self._y2.Eval(context), self._integral_value(context),
            constants, self._geometry)
        if margin < FORCE_MARGIN_MIN:
            raise theorem1_singular(float(margin), context.get_time())
        return F_d.ravel(), z_dot

    def _calc_output(self, context, output) -> None:
        output.SetFromVector(self._calc(context)[0])

    def _integral_value(self, context) -> np.ndarray:
        if self._sampled:  # a writeable copy, as in the continuous case (one kernel type)
            return context.get_discrete_state().value(self._integral).copy()
        return context.get_continuous_state_vector().CopyToVector()

    def saturated(self, context) -> bool:
        """Whether the integral is held: the rotor allocation is outside its envelope
        (always False without ``anti_windup``)."""
        return (self._allocation_status is not None and STATUS_LAYOUT.block(
            self._allocation_status.Eval(context), "status") != EXACT)

    def _integrate(self, context, state):
        if self.saturated(context):
            return  # the unrestricted update's state starts as the current one: held
        state.get_mutable_discrete_state().set_value(self._integral, self._integral_step(
            context, self._integral_value(context))[1])

    def _integral_step(self, context, integral):
        return locked_kernel.integral_step(
            self._state.Eval(context), self._y2.Eval(context), integral, self._constants,
            self._geometry, self._config.control_period)

    def force(self, context) -> Jet:
        """F_d with its first two derivatives, as a jet."""
        return Jet.from_derivatives(self.get_output_port().Eval(context).reshape(3, 3))


class _ContinuousLockedController(LockedController):
    """LockedController with its integral as continuous state (control_period = 0)."""

    def DoCalcTimeDerivatives(self, context, derivatives):
        integral = context.get_continuous_state_vector().CopyToVector()
        rate = (np.zeros(3) if self.saturated(context)
                else self._integral_step(context, integral)[0])
        derivatives.get_mutable_vector().SetFromVector(rate)
