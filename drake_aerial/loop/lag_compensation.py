"""Feature: the lag compensator (not in the paper), a lead-lag (1 + T_lead s) /
(1 + T_pole s) between the controller and the actuators (systems.lag_compensator)."""

from __future__ import annotations

from drake_aerial.loop.step import Step
from drake_aerial.model.layouts import command_layout
from drake_aerial.systems.lag_compensator import lag_compensator


def lead_lag(loop):
    """(T_lead, T_pole) of the scenario's controller; None without a compensator."""
    config = loop.scenario.controller
    if not config.lag_compensation_lead > 0:
        return None
    return config.lag_compensation_lead, config.lag_compensation_pole


def _add(loop, config) -> None:
    """``lag_compensator`` on LoopOptions.lead_channels, started at the trim; replaces
    actuator_command by its output."""
    lead, pole = config
    compensator = loop.add("lag_compensator", lag_compensator(
        lead=lead, pole=pole, size=command_layout(loop.resolved.n).size,
        trim=loop.parts.get("trim"), channels=loop.options.lead_channels))
    command = loop.replace("actuator_command", compensator.get_output_port())
    loop.connect(command, compensator.get_input_port())


LAG_COMPENSATION = Step("lag_compensation", lead_lag, _add)
