"""Feature: the random disturbance on the plant (systems.disturbance: drawn from the
scenario's seed when the diagram is built)."""

from __future__ import annotations

from drake_aerial.bounds import MAX_DISTURBANCE_SAMPLES
from drake_aerial.loop.step import Step
from drake_aerial.systems.disturbance import DisturbanceSource
from drake_aerial.validation import BadInputError


def _add(loop, config) -> None:
    """Publishes the disturbance (the input mapping reads and logs it)."""
    scenario = loop.scenario
    source = loop.add("disturbance", DisturbanceSource(
        config=config, n=loop.resolved.n, seed=scenario.random_seed,
        duration=scenario.duration))
    loop.publish("disturbance", source.get_output_port())


def _check(scenario, model) -> None:
    config = scenario.disturbance
    if config is None:
        return
    config.validate(model.parameters.n)
    if scenario.duration / config.sample_interval > MAX_DISTURBANCE_SAMPLES:
        raise BadInputError(f"duration={scenario.duration!r} over disturbance.sample_interval="
                            f"{config.sample_interval!r} needs more than "
                            f"{MAX_DISTURBANCE_SAMPLES:.0e} disturbance samples")


#: Absent when the scenario's disturbance is null.
DISTURBANCE = Step("disturbance", lambda loop: loop.scenario.disturbance, _add,
                   check=_check)
