"""Feature: the lag compensator (not in the paper), a lead-lag (1 + T_lead s) /
(1 + T_pole s) between the controller and the actuators (systems.lag_compensator)."""

from __future__ import annotations

from drake_aerial.loop.step import Step
from drake_aerial.model.layouts import command_layout
from drake_aerial.systems.lag_compensator import lag_compensator


def _add(loop, config) -> None:
    """``lag_compensator`` on LoopOptions.lead_channels, started at the trim; replaces
    actuator_command by its output."""
    compensator = loop.add("lag_compensator", lag_compensator(
        lead=config.lag_compensation_lead, pole=config.lag_compensation_pole,
        size=command_layout(loop.resolved.n).size, trim=loop.parts.get("trim"),
        channels=loop.options.lead_channels))
    command = loop.replace("actuator_command", compensator.get_output_port())
    loop.connect(command, compensator.get_input_port())


def _config(loop):
    """The controller's config when it has a compensator (its lead is not null)."""
    config = loop.scenario.controller
    return None if config.lag_compensation_lead is None else config


#: Absent when controller.lag_compensation_lead is null (the default).
LAG_COMPENSATION = Step("lag_compensation", _config, _add)
