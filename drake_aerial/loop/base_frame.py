"""The controller's base frame C (a model file whose base frame is off the base COM, or
whose joint 1 misses it: ``resolved.p_BC``): ``controller_base_frame`` gives the
controllers and observers the state of C (systems.base_frame) in place of the plant's."""

from __future__ import annotations

from drake_aerial.loop.step import Step
from drake_aerial.systems.base_frame import ControllerBaseFrame


def _add(loop, p_BC) -> None:
    """Replaces controller_state by the state of C."""
    shift = loop.add("controller_base_frame", ControllerBaseFrame(n=loop.resolved.n,
                                                                  p_BC=p_BC))
    state = loop.replace("controller_state", shift.GetOutputPort("state"))
    loop.connect(state, shift.GetInputPort("plant_state"))


#: Absent when C is the plant's base frame B (p_BC = None).
BASE_FRAME = Step("base_frame", lambda loop: loop.resolved.p_BC, _add)
