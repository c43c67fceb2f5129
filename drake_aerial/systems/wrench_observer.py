"""WrenchObserver: the momentum observers of the external force on the COM and of the
external generalized force on the shape system (control.compensation); the applied input
they take is the output of the controller's model of the actuator chain
(actuator_chain.ActuatorModel)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aerial.control import compensation_kernel
from drake_aerial.control.compensation import CompensationConfig
from drake_aerial.control.layouts import observer_memory_layout
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.math.so3 import TILT_MARGIN_MIN
from drake_aerial.model.geometry_kernels import geometry_constants
from drake_aerial.model.layouts import command_layout, velocities_layout
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import StateLayout, make_plant


class WrenchObserver(LeafSystem):
    """First-order generalized-momentum observers on the controller's model, one tick
    per control period.

    .. pydrake_system::

        name: WrenchObserver
        input_ports:
        - plant_state
        - applied
        output_ports:
        - wrench_estimate

    ``applied`` is the input (<F0, z1>, <F0, z1_perp>, tau0, tau_r) that the plant is
    taken to receive: the output of `ActuatorModel` (the command through a model of the
    compensator, delay and lag), not a measurement. ``wrench_estimate`` = (f_hat, world
    frame, N; tau_hat: base torque, base frame, and joint torques, N m),
    the estimated external forces that the model does not explain, held between ticks;
    tau_hat stays zero unless ``config.torque_observer``.
    """

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: CompensationConfig, control_period: float):
        super().__init__()
        p = controller_parameters.validate()
        n = p.n
        self._n = n
        self._config = config.validate(control_period)
        self._shape = bool(config.torque_observer)
        self._decomposition = DynamicsDecomposition(make_plant(p), n)
        self._state = self.DeclareVectorInputPort("plant_state", StateLayout(n).size)
        self._applied = self.DeclareVectorInputPort("applied", command_layout(n).size)
        self._constants = compensation_kernel.observer_constants(
            self._config, p, self._decomposition.m, control_period)
        self._geometry = geometry_constants(p, TILT_MARGIN_MIN)
        # The kernel's memory (control.layouts.observer_memory_layout) in two groups: the
        # estimate (the output, first) and the rest.
        layout = observer_memory_layout(n)
        self._size = layout.slice("estimate").stop
        self._estimate = self.DeclareDiscreteState(self._size)
        self._memory = self.DeclareDiscreteState(layout.size - self._size)
        # Dummy plant terms when the shape observer is off (the kernel does not read them).
        velocities = velocities_layout(n).size
        self._no_terms = (np.zeros((velocities, velocities)), np.zeros(velocities),
                          np.zeros(3), np.zeros((3, n)))
        self.DeclareStateOutputPort("wrench_estimate", self._estimate)
        self.DeclarePeriodicUnrestrictedUpdateEvent(control_period, 0.0, self._tick)

    def _tick(self, context, state):
        x = self._state.Eval(context)
        discrete = context.get_discrete_state()
        memory = np.concatenate([discrete.value(self._estimate),
                                 discrete.value(self._memory)])
        terms = (self._decomposition.plant_terms_of_state(x) if self._shape
                 else self._no_terms)
        memory = compensation_kernel.observer_tick(
            x, self._applied.Eval(context), memory, self._constants, self._geometry,
            *terms, self._shape)
        mutable = state.get_mutable_discrete_state()
        mutable.set_value(self._estimate, memory[: self._size])
        mutable.set_value(self._memory, memory[self._size:])
