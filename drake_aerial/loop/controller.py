"""The controller step: the paper's cascade (the locked law (39) feeding the shape law
(27): ``loop.make_controller``, simulation.diagram's CascadeController), on the bus entry
controller_state."""

from __future__ import annotations

from drake_aerial.control.config import Implementation
from drake_aerial.loop.step import Step, always
from drake_aerial.systems.fused_controller import FusedController
from drake_aerial.validation import BadInputError


def _add(loop, scenario) -> None:
    """Reads controller_state, y2_derivatives and, when the features ask for them
    (LoopOptions), wrench_estimate and allocation_status; publishes command (u, logged)
    and actuator_command (what the actuators take: u until the lag compensator replaces
    it), and logs the shape law's diagnostics."""
    options = loop.options
    if scenario.controller.implementation == Implementation.FUSED:
        controller = _add_fused(loop, scenario)
    else:
        controller = loop.add("controller", loop.make_controller(
            controller_parameters=loop.resolved.controller_parameters,
            config=scenario.controller, initial_phi=loop.parts["initial_phi"],
            compensated=options.compensated, anti_windup=options.anti_windup,
            force_feedforward=options.force_feedforward))
    loop.subscribe_inputs(controller, rename={"plant_state": "controller_state"})
    loop.publish("command", controller.GetOutputPort("u"))
    loop.publish("actuator_command", controller.GetOutputPort("u"))
    loop.log("command")
    loop.log("shape_diagnostics", controller.GetOutputPort("shape_diagnostics"))


def _add_fused(loop, scenario):
    """The fused controller (systems.fused_controller) in place of the flatness inverse
    and the cascade: it reads the trajectory source's compiled call and publishes
    y2_derivatives itself."""
    branches = loop.parts["reference_branches"]
    source = loop.parts["flat_output_trajectory"]
    controller = loop.add("controller", FusedController(
        controller_parameters=loop.resolved.controller_parameters,
        config=scenario.controller, flat_output=source.flat_output,
        screw=source.screw_arguments,
        initial_r1a=branches.r1a, initial_phi=branches.phi,
        rest_offsets=branches.rest_offsets, anti_windup=loop.options.anti_windup,
        within_bounds=loop.within_bounds))
    loop.publish("y2_derivatives", controller.GetOutputPort("y2_derivatives"))
    return controller


#: What the fused controller does not run, as (whether the scenario has it, its name).
FUSED_REFUSED = (
    (lambda s: not s.controller.control_period > 0,
     "controller.control_period = 0 (the continuous laws)"),
    (lambda s: s.compensation.enabled, "compensation (the wrench observer's estimate)"),
    (lambda s: s.force_task is not None, "force_task (the force loop on y1,d)"),
)


def fused_refusal(scenario) -> str | None:
    """The first feature of ``scenario`` that the fused controller does not run (its
    name as FUSED_REFUSED says it), or None when the fused controller runs it."""
    for present, name in FUSED_REFUSED:
        if present(scenario):
            return name
    return None


def _check(scenario, model) -> None:
    """controller.implementation = fused: BadInputError naming the first feature of the
    scenario that the fused controller does not run."""
    if scenario.controller.implementation != Implementation.FUSED:
        return
    refused = fused_refusal(scenario)
    if refused is not None:
        raise BadInputError(f"controller.implementation=fused does not run {refused}: "
                            "use controller.implementation=blocks")


CONTROLLER = Step("controller", always, _add, check=_check)
