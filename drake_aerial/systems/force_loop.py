"""ForceLoop: the normal-force outer loop between the flat-output source and the flatness
inverse (control.force_admittance, control.force_task)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aerial.control.force_admittance import ORDER, ForceAdmittance
from drake_aerial.control.force_task import ForceSource, ForceTaskConfig
from drake_aerial.math.layout import Layout
from drake_aerial.planning.layouts import y1_layout
from drake_aerial.systems.caching import object_value_producer

#: The discrete state: the filter's state z, the held force error e_F, the time of the
#: last tick and the normal force sensed there.
STATE_LAYOUT = Layout.of(("z", ORDER), ("e_F", ()), ("t", ()), ("sensed", ()))
#: force_diagnostics: f_d, the sensed normal force <n, F> at the last tick, delta and
#: its derivatives 1..4.
DIAGNOSTICS_LAYOUT = Layout.of(("f_d", ()), ("sensed", ()), ("delta", ORDER))


class ForceLoop(LeafSystem):
    """Offsets the end-effector position reference along the contact normal so that the
    sensed normal force follows the task's desired one.

    .. pydrake_system::

        name: ForceLoop
        input_ports:
        - y1_derivatives
        - contact_force_W
        output_ports:
        - y1_derivatives
        - force_diagnostics

    ``y1_derivatives`` (both) is the flat output's packed port (planning.layouts
    y1_layout); the output is the input with p_WE's derivatives 0..4 replaced by those of
    p_WE - delta n. ``contact_force_W`` is the sensed force of the environment on the
    tool (N, world frame): the wrist sensor's, or with ``config.force_source`` =
    observer the momentum observer's estimate of the external force on the COM (which
    also holds the forces the controller's model does not explain). At every control tick the force error e_F = f_d(t) -
    <n, contact_force_W> is sampled and held, and the filter's state advanced by its exact
    zero-order-hold transition (`ForceAdmittance`); between ticks the output is the exact
    solution at time t, so delta is one C^4 function of time whose derivatives 0..4 are
    the filter's (no numerical differentiation), read at any time. A discrete update,
    rather than continuous state, keeps that chain exact: the integrator's error would
    otherwise enter delta and its derivatives differently, and the force (sensed at the
    tick) is held between ticks anyway. While delta and its derivatives are exactly zero
    (no force error yet) the output is the input, bit for bit. At a tick where the
    integral is beyond ``config.max_offset`` and the error would drive it further (the
    contact lost) the held error is 0: the offset stops growing, still C^4.

    delta is the filter's output plus the desired force's feed-forward f_d(t) / k_c
    (``config.contact_stiffness``; C^4 with f_d, its derivatives in closed form).

    ``force_diagnostics`` = (f_d, the sensed normal force at the last tick, delta and its
    derivatives 1..4).
    """

    def __init__(self, *, config: ForceTaskConfig, n: int, control_period: float):
        super().__init__()
        if not control_period > 0:
            raise ValueError(f"control_period={control_period!r} must be positive (the "
                             "force loop samples the force at the control tick)")
        self._config = config
        self._normal = config.unit_normal()
        self._filter = ForceAdmittance(config.gain, config.time_constant)
        self._period = float(control_period)
        self._holds_without_task = config.force_source == ForceSource.OBSERVER
        self._layout = y1_layout(n)
        self._p = self._layout.slice("p_WE")
        size = self._layout.size
        self._y1 = self.DeclareVectorInputPort("y1_derivatives", size)
        self._force = self.DeclareVectorInputPort("contact_force_W", 3)
        self._state = self.DeclareDiscreteState(STATE_LAYOUT.size)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._tick)
        self._delta = self.DeclareCacheEntry(
            description="delta_derivatives",
            value_producer=object_value_producer(self._calc_delta),
            prerequisites_of_calc={self.time_ticket(), self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "y1_derivatives", size, self._calc_y1,
            prerequisites_of_calc={self._delta.ticket(), self._y1.ticket()})
        self.DeclareVectorOutputPort(
            "force_diagnostics", DIAGNOSTICS_LAYOUT.size, self._calc_diagnostics,
            prerequisites_of_calc={self._delta.ticket(), self.xd_ticket()})

    @property
    def admittance(self) -> ForceAdmittance:
        return self._filter

    def normal_force(self, context) -> float:
        """<n, contact_force_W> at the input now."""
        return float(self._normal @ self._force.Eval(context))

    def _advanced(self, context, state) -> np.ndarray:
        dt = context.get_time() - float(STATE_LAYOUT.block(state, "t"))
        return self._filter.advance(STATE_LAYOUT.block(state, "z"),
                                    float(STATE_LAYOUT.block(state, "e_F")), dt)

    def _tick(self, context, discrete_state) -> None:
        state = context.get_discrete_state(self._state).get_value()
        z = self._advanced(context, state)
        t = context.get_time()
        sensed = self.normal_force(context)
        desired = self._config.desired_normal_force(t)
        e = desired - sensed
        # Conditional integration: the integral (z[0]) is not driven beyond max_offset;
        # on the observer's reading (not zero out of contact: it holds the disturbance
        # too) it is held while no force is asked for (approach, end of the retreat).
        if abs(z[0]) >= self._config.max_offset and e * z[0] > 0:
            e = 0.0
        if self._holds_without_task and desired == 0.0:
            e = 0.0
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            STATE_LAYOUT.pack(z=z, e_F=e, t=t, sensed=sensed))

    def _calc_delta(self, context) -> np.ndarray:
        state = context.get_discrete_state(self._state).get_value()
        return (self._filter.derivatives(self._advanced(context, state))
                + self._config.feedforward_depth_derivatives(context.get_time()))

    def _calc_y1(self, context, output) -> None:
        y1 = self._y1.Eval(context)
        delta = self._delta.Eval(context)
        if not np.any(delta):   # no offset: the input as it is
            output.SetFromVector(y1)
            return
        y1 = np.array(y1)
        p = y1[self._p].reshape(ORDER, 3) - np.outer(delta, self._normal)
        y1[self._p] = p.ravel()
        output.SetFromVector(y1)

    def _calc_diagnostics(self, context, output) -> None:
        state = context.get_discrete_state(self._state).get_value()
        desired = self._config.desired_normal_force(context.get_time())
        output.SetFromVector(DIAGNOSTICS_LAYOUT.pack(
            f_d=desired, sensed=float(STATE_LAYOUT.block(state, "sensed")),
            delta=self._delta.Eval(context)))
