"""ControllerBaseFrame: the plant's state of its base frame B as the state of the
controller's base frame C (``model.base_frame``), for every block that reads the state
in the paper's terms."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_aerial.model.base_frame import state_of_c
from drake_aerial.model.plant import StateLayout


class ControllerBaseFrame(LeafSystem):
    """The state of C, B translated by ``p_BC`` (base axes).

    .. pydrake_system::

        name: ControllerBaseFrame
        input_ports:
        - plant_state
        output_ports:
        - state

    Both are (q, v) in the plant's layout; ``state`` holds C's origin and its velocity
    where ``plant_state`` holds B's. The output depends on the input alone."""

    def __init__(self, *, n: int, p_BC):
        super().__init__()
        self._n = n
        self._p_BC = np.array(p_BC, dtype=float)
        if self._p_BC.shape != (3,) or not np.all(np.isfinite(self._p_BC)):
            raise ValueError(f"p_BC={p_BC!r} must be a finite 3-vector")
        size = StateLayout(n).size
        self._input = self.DeclareVectorInputPort("plant_state", size)
        self.DeclareVectorOutputPort(
            "state", size, self._calc,
            prerequisites_of_calc={self.input_port_ticket(self._input.get_index())})

    def _calc(self, context, output: BasicVector):
        output.SetFromVector(state_of_c(self._input.Eval(context), self._p_BC, self._n))


__all__ = ["ControllerBaseFrame"]
