"""ControllerSystem: what the locked and the shape controllers share."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_aerial.control.config import ControllerConfig
from drake_aerial.control.layouts import estimate_layout
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.planning.layouts import y2_layout


class ControllerSystem(LeafSystem):
    """What both controllers share: their own (perturbed) model and the feedback ports
    ``plant_state`` and ``y2_derivatives``. ``compensated``: the port
    ``wrench_estimate`` exists; ``force_feedforward`` (with it): the laws cancel its f_hat
    (compensation.force_observer; tau_hat is zero unless the torque observer runs)."""

    def __init__(self, *, controller_parameters: AerialManipulatorParameters,
                 config: ControllerConfig, compensated: bool = False,
                 force_feedforward: bool = True):
        super().__init__()
        self._parameters = controller_parameters.validate()
        n = controller_parameters.n
        self._n = n
        self._config = config.validate(n)
        self._decomposition = DynamicsDecomposition(make_plant(controller_parameters), n)
        self._state = self.DeclareVectorInputPort("plant_state", StateLayout(n).size)
        self._y2 = self.DeclareVectorInputPort("y2_derivatives", y2_layout(n).size)
        # With compensation (control.compensation), the WrenchObserver's estimate
        # (control.layouts.estimate_layout); without it the port does not exist.
        self._estimate = estimate_layout(n)
        self._wrench = (self.DeclareVectorInputPort("wrench_estimate", self._estimate.size)
                        if compensated else None)
        self._force_feedforward = bool(compensated and force_feedforward)

    def _compensated_gravity(self, context, constants, weight: slice,
                             gravity: slice | None = None, m: float = 0.0) -> np.ndarray:
        """``constants`` with the model's weight m g (at ``weight``) and, when given, the
        gravity vector g (at ``gravity``) moved by the estimated external force on the
        COM: the laws then ask R0,d F0 = F_d - m g - f_hat. Unchanged without
        compensation or without the force observer."""
        if not self._force_feedforward:
            return constants
        f_hat = self._estimate.block(self._wrench.Eval(context), "f_hat_W")
        constants = constants.copy()
        constants[weight] += f_hat
        if gravity is not None:
            constants[gravity] += f_hat / m
        return constants

    def _tau_hat(self, context) -> np.ndarray:
        """The estimated external generalized force on the shape system (tau0, tau_r)."""
        return self._estimate.block(self._wrench.Eval(context), "tau_hat")


__all__ = ["ControllerSystem"]
