"""Feature: a force task on a surface (control.force_task): the normal force loop
(systems.force_loop) between the flat output and the flatness inverse, reading the
contact force from the wrist sensor or from the wrench observer's estimate."""

from __future__ import annotations

from drake_aerial.control.force_task import ForceSource
from drake_aerial.loop.step import Step
from drake_aerial.systems.force_loop import ForceLoop
from drake_aerial.validation import BadInputError


def _from_sensor(loop, force_input) -> None:
    """The wrist sensor's contact_force_W; no tool: a zero force (``no_contact_force``)."""
    loop.connect(loop.port_or_zero("contact_force_W", 3, "no_contact_force"), force_input)


def _from_observer(loop, force_input) -> None:
    """The wrench observer's f_hat: observer_force_W, which the compensation feature
    publishes when a step wants it."""
    loop.subscribe("observer_force_W", force_input)


#: force_task.force_source -> how the loop's contact_force_W input is wired.
FORCE_SOURCES = {ForceSource.SENSOR: _from_sensor, ForceSource.OBSERVER: _from_observer}


def _add(loop, config) -> None:
    """``force_loop`` replaces y1_derivatives by the reference offset along the normal;
    its diagnostics are logged (part force_loop)."""
    force_loop = loop.add("force_loop", ForceLoop(
        config=config, n=loop.resolved.n,
        control_period=loop.scenario.controller.control_period))
    y1 = loop.replace("y1_derivatives", force_loop.GetOutputPort("y1_derivatives"))
    loop.connect(y1, force_loop.GetInputPort("y1_derivatives"))
    FORCE_SOURCES[config.force_source](loop, force_loop.GetInputPort("contact_force_W"))
    loop.log("force_loop", force_loop.GetOutputPort("force_diagnostics"))


def _check(scenario, model) -> None:
    task = scenario.force_task
    if task is None:
        return
    task.validate()
    if not scenario.controller.control_period > 0:
        raise BadInputError("force_task needs controller.control_period > 0 (the "
                            "force loop samples the force at the control tick)")
    if task.desired_force > 0 and scenario.environment.tool is None:
        raise BadInputError("force_task.desired_force > 0 needs environment.tool (the "
                            "wrist sensor that reads the contact force)")
    if task.force_source == ForceSource.OBSERVER:
        _check_observer_source(scenario)


def _check_observer_source(scenario) -> None:
    """force_task.force_source = observer: the wrench_observer must be possible and its
    estimate must be able to hold the desired force."""
    task, compensation = scenario.force_task, scenario.compensation
    period = scenario.controller.control_period
    if not compensation.time_constant >= 4 * period:
        raise BadInputError(f"force_task.force_source=observer: compensation."
                            f"time_constant={compensation.time_constant!r} must be >= 4 "
                            f"control periods ({4 * period!r} s)")
    if not compensation.force_limit > task.desired_force:
        raise BadInputError(f"force_task.force_source=observer: compensation.force_limit="
                            f"{compensation.force_limit!r} must exceed force_task."
                            f"desired_force={task.desired_force!r} (the estimate is "
                            "clamped there)")


#: Absent without a force task.
FORCE_TASK = Step("force_task", lambda loop: loop.scenario.force_task, _add, check=_check)
