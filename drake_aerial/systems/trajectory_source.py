"""FlatOutputTrajectorySource: the desired flat output y1,d(t) and its derivatives."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_aerial.math.jet import Jet
from drake_aerial.systems.caching import object_value_producer
from drake_aerial.planning.trajectories import (
    FLAT_ORDER, FlatOutput, JointReference, evaluate_flat_output)

_K = FLAT_ORDER + 1


def flat_output_from_ports(t: float, R: np.ndarray, p: np.ndarray, r: np.ndarray) -> FlatOutput:
    """Rebuilds the jets from the stacked derivative vectors of the source's ports."""
    return FlatOutput(t=t, R_t=Jet.from_derivatives(R.reshape(_K, 3, 3)),
                      p_t=Jet.from_derivatives(p.reshape(_K, 3)),
                      r_rest=Jet.from_derivatives(r.reshape(_K, -1)))


class FlatOutputTrajectorySource(LeafSystem):
    """The end-effector pose and joints r2..rn to track, with derivatives 0..4.

    .. pydrake_system::

        name: FlatOutputTrajectorySource
        output_ports:
        - R_WE_derivatives
        - p_WE_derivatives
        - r_rest_derivatives

    Each port stacks [x, x', x'', x''', x''''] of its quantity (R_WE row-major). The
    outputs depend on time only.
    """

    def __init__(self, *, pose_trajectory, joint_references: list[JointReference]):
        super().__init__()
        pose_trajectory.validate()
        self._pose = pose_trajectory
        self._joints = list(joint_references)
        n_rest = len(self._joints)
        self._flat_cache = self.DeclareCacheEntry(
            description="flat_output",
            value_producer=object_value_producer(self._calc_flat),
            prerequisites_of_calc={self.time_ticket()})
        time_only = {self.time_ticket()}
        self.DeclareVectorOutputPort(
            "R_WE_derivatives", 9 * _K, self._calc_R, prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort(
            "p_WE_derivatives", 3 * _K, self._calc_p, prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort(
            "r_rest_derivatives", n_rest * _K, self._calc_r, prerequisites_of_calc=time_only)

    def evaluate(self, t: float) -> FlatOutput:
        """y1,d at time t, without a context."""
        return evaluate_flat_output(self._pose, self._joints, t)

    def _calc_flat(self, context):
        return self.evaluate(context.get_time())

    def _flat(self, context) -> FlatOutput:
        return self._flat_cache.Eval(context)

    def _calc_R(self, context, output: BasicVector):
        output.SetFromVector(self._flat(context).R_t.derivatives().ravel())

    def _calc_p(self, context, output: BasicVector):
        output.SetFromVector(self._flat(context).p_t.derivatives().ravel())

    def _calc_r(self, context, output: BasicVector):
        output.SetFromVector(self._flat(context).r_rest.derivatives().ravel())
