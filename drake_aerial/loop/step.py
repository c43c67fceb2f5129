"""Step: one entry of the loop's registry (a block of the paper's loop, or an optional
feature), and ``apply``, which builds a LoopBuilder's loop from a sequence of them."""

from __future__ import annotations

import typing
from dataclasses import dataclass


@dataclass(frozen=True)
class Step:
    """A block of the loop, or an optional feature: its systems, wiring and logged ports
    (``add``), what it changes in other blocks (``configure``) and the checks of its
    configuration against the rest of the scenario (``check``).

    - ``config(loop)``: the step's configuration (its section of the scenario); None
      when absent, and then the step does nothing at all;
    - ``configure(loop, config)``: before any system is added, what the step changes in
      others' blocks (``loop.options``, ``loop.add_to_plant``);
    - ``add(loop, config)``: its systems (``loop.add``), its wiring through the bus, and
      its logged ports (``loop.log``);
    - ``check(scenario, model)``: raises BadInputError naming the field when the
      scenario's configuration of the step cannot run with the rest (run when the
      scenario is validated, before any diagram is built).
    """
    name: str
    config: typing.Callable
    add: typing.Callable
    configure: typing.Optional[typing.Callable] = None
    check: typing.Optional[typing.Callable] = None


def always(loop):
    """The config of a block every loop has: the scenario."""
    return loop.scenario


def apply(loop, steps) -> None:
    """Configures, then adds, every step of ``steps`` (in order) whose config is present,
    then wires the subscriptions (``loop.wire``)."""
    present = [(step, step.config(loop)) for step in steps]
    present = [(step, config) for step, config in present if config is not None]
    for step, config in present:
        if step.configure is not None:
            step.configure(loop, config)
    for step, config in present:
        step.add(loop, config)
    loop.wire()


def check(steps, scenario, model) -> None:
    """Every step's ``check`` (in order) on a scenario and its resolved model."""
    for step in steps:
        if step.check is not None:
            step.check(scenario, model)
