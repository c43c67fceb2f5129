"""InputMapping: the paper's input u = (F0, tau0, tau_r) plus a disturbance, onto the
plant's ``applied_spatial_force`` and ``actuation`` ports."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_aerial.model import sdf
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import StateLayout


class InputMapping(LeafSystem):
    """Applies F0 (in span(z1, z1_perp)) and tau0 to the base at joint 1, and tau_r.

    .. pydrake_system::

        name: InputMapping
        input_ports:
        - u
        - disturbance (optional)
        - plant_state
        output_ports:
        - applied_spatial_force
        - actuation

    ``u`` is (<F0, z1>, <F0, z1_perp>, tau0, tau_r) with F0 and tau0 in the base frame.
    ``disturbance`` is (force on the base, torque on the base, joint torques), base frame,
    the force in all three directions (the unactuated one included); left unconnected, it
    is zero. Both act at the base origin, which is joint 1 and the base COM.
    """

    def __init__(self, *, plant: MultibodyPlant, parameters: AerialManipulatorParameters):
        super().__init__()
        n = parameters.n
        self._n = n
        self._layout = StateLayout(n)
        self._base_index = plant.GetBodyByName(sdf.BASE_BODY).index()
        self._plane = np.column_stack([parameters.z1, parameters.z1_perp])
        self._u = self.DeclareVectorInputPort("u", 5 + n)
        self._disturbance = self.DeclareVectorInputPort("disturbance", 6 + n)
        self._state = self.DeclareVectorInputPort("plant_state", 13 + 2 * n)
        self.DeclareAbstractOutputPort(
            "applied_spatial_force",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_force,
            prerequisites_of_calc={self._u.ticket(), self._disturbance.ticket(),
                                   self._state.ticket()})
        self.DeclareVectorOutputPort(
            "actuation", n, self._calc_actuation,
            prerequisites_of_calc={self._u.ticket(), self._disturbance.ticket()})

    def _disturbance_value(self, context) -> np.ndarray:
        if not self._disturbance.HasValue(context):
            return np.zeros(6 + self._n)
        return self._disturbance.Eval(context)

    def _calc_spatial_force(self, context, output: AbstractValue):
        u = self._u.Eval(context)
        d = self._disturbance_value(context)
        R_WB = self._layout.rotation(self._state.Eval(context)[:7])
        force_B = self._plane @ u[0:2] + d[0:3]
        torque_B = u[2:5] + d[3:6]
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = self._base_index
        applied.p_BoBq_B = np.zeros(3)
        applied.F_Bq_W = SpatialForce(R_WB @ torque_B, R_WB @ force_B)
        output.set_value([applied])

    def _calc_actuation(self, context, output: BasicVector):
        output.SetFromVector(self._u.Eval(context)[5:] + self._disturbance_value(context)[6:])
