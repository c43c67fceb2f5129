"""Feature: the wrench observer (control.compensation, beyond the paper's law: its
Remark 8), on a model of the actuator chain (ActuatorModel): its estimate fed forward
into both laws when compensation names an observer, and read by the force loop when a
force task's force_source is the observer."""

from __future__ import annotations

from pydrake.systems.primitives import Demultiplexer

from drake_aerial.control.layouts import estimate_layout
from drake_aerial.loop.step import Step
from drake_aerial.model.layouts import command_layout
from drake_aerial.systems.actuator_chain import ActuatorModel
from drake_aerial.systems.wrench_observer import WrenchObserver


def _configure(loop, config) -> None:
    loop.options.compensated = config.enabled
    loop.options.force_feedforward = config.force_observer


def _add(loop, config) -> None:
    """command -> actuator_model -> wrench_observer (with controller_state), when the laws
    cancel its estimate or a step wants observer_force_W. The observer's applied input is
    the command through the controller's model of the compensator, delay and lag
    (nominal values), not the actuators' own output: the applied input is not measured;
    with a platform the model has the allocation and the motors. Publishes and logs
    wrench_estimate (the laws read it when compensated), and observer_force_W (f_hat in
    the world, through ``observer_force``) when wanted."""
    wanted = loop.wants("observer_force_W")
    if not (config.enabled or wanted):
        return
    resolved, scenario = loop.resolved, loop.scenario
    controller_config = scenario.controller
    parameters = resolved.controller_parameters
    model = loop.add("actuator_model", ActuatorModel(
        actuators=scenario.actuators, size=command_layout(parameters.n).size,
        control_period=controller_config.control_period,
        lead=controller_config.lag_compensation_lead or 0.0,
        pole=controller_config.lag_compensation_pole, trim=loop.parts["trim"],
        platform=resolved.platform, parameters=parameters))
    observer = loop.add("wrench_observer", WrenchObserver(
        controller_parameters=parameters, config=config,
        control_period=controller_config.control_period))
    loop.connect(loop.port("command"), model.GetInputPort("command"))
    loop.connect(model.GetOutputPort("applied"), observer.GetInputPort("applied"))
    loop.subscribe("controller_state", observer.GetInputPort("plant_state"))
    estimate = observer.GetOutputPort("wrench_estimate")
    loop.publish("wrench_estimate", estimate)
    loop.log("wrench_estimate")
    if wanted:
        layout = estimate_layout(parameters.n)
        split = loop.add("observer_force", Demultiplexer(layout.sizes))
        loop.connect(estimate, split.get_input_port())
        loop.publish("observer_force_W",
                     split.get_output_port(layout.names.index("f_hat_W")))


def _check(scenario, model) -> None:
    scenario.compensation.validate(scenario.controller.control_period)


COMPENSATION = Step("compensation", lambda loop: loop.scenario.compensation, _add,
                    configure=_configure, check=_check)
