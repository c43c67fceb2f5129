"""The controller step: the paper's cascade (the locked law (39) feeding the shape law
(27): ``loop.make_controller``, simulation.diagram's CascadeController), on the bus entry
controller_state."""

from __future__ import annotations

from drake_aerial.loop.step import Step, always


def _add(loop, scenario) -> None:
    """Reads controller_state, y2_derivatives and, when the features ask for them
    (LoopOptions), wrench_estimate and allocation_status; publishes command (u, logged)
    and actuator_command (what the actuators take: u until the lag compensator replaces
    it), and logs the shape law's diagnostics."""
    options = loop.options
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


CONTROLLER = Step("controller", always, _add)
