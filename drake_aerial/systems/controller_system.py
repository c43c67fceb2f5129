"""ControllerSystem: what the locked and the shape controllers share."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aerial.control.config import ControllerConfig
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.planning.layouts import y2_layout


class ControllerSystem(LeafSystem):
    """What both controllers share: their own (perturbed) model and the feedback ports
    ``plant_state`` and ``y2_derivatives``."""

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: ControllerConfig, compensated: bool = False):
        super().__init__()
        self._parameters = controller_parameters.validate()
        n = controller_parameters.n
        self._n = n
        self._config = config.validate(n)
        self._decomposition = DynamicsDecomposition(make_plant(controller_parameters), n)
        self._state = self.DeclareVectorInputPort("plant_state", StateLayout(n).size)
        self._y2 = self.DeclareVectorInputPort("y2_derivatives", y2_layout(n).size)
        # With compensation (control.compensation), the WrenchObserver's estimate
        # (f_hat (3), tau_hat (3 + n)); without it the port does not exist.
        self._wrench = (self.DeclareVectorInputPort("wrench_estimate", 6 + n)
                        if compensated else None)

    def _gravity_offset(self, context, constants, at: int, m: float) -> np.ndarray:
        """``constants`` with the model's weight m g at ``at`` (and, when ``m`` > 0, the
        gravity vector g just after it) moved by the estimated external force on the COM:
        the laws then ask R0,d F0 = F_d - m g - f_hat. Unchanged without compensation."""
        if self._wrench is None:
            return constants
        f_hat = self._wrench.Eval(context)[:3]
        constants = constants.copy()
        constants[at: at + 3] += f_hat
        if m > 0:
            constants[at + 3: at + 6] += f_hat / m
        return constants


__all__ = ["ControllerSystem"]
