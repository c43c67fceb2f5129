"""Feature: spring-damper stops at the joint limits (model.joint_stops,
systems.joint_stops), on the plant's generalized force."""

from __future__ import annotations

from drake_aerial.loop.step import Step
from drake_aerial.systems.joint_stops import JointStops
from drake_aerial.validation import BadInputError


def _add(loop, config) -> None:
    """Reads plant_state (the true state: a stop is physics, not control)."""
    resolved = loop.resolved
    stops = loop.add("joint_stops", JointStops(
        n=resolved.n, config=config,
        limits=[(limit.lower, limit.upper) for limit in resolved.joint_limits]))
    loop.connect(loop.port("plant_state"), stops.GetInputPort("plant_state"))
    loop.connect(stops.GetOutputPort("generalized_force"),
                 loop.parts["plant"].get_applied_generalized_force_input_port())


def _check(scenario, model) -> None:
    stops = scenario.joint_stops
    if stops is None:
        return
    stops.validate()
    if not any(limit.finite for limit in model.joint_limits):
        raise BadInputError("joint_stops needs joints with limits: a model_file whose "
                            "chain has finite joint limits")


#: Absent when the scenario's joint_stops is null (the default).
JOINT_STOPS = Step("joint_stops", lambda loop: loop.scenario.joint_stops, _add,
                   check=_check)
