"""Each feature module of the loop's registry alone: a registry of the paper's blocks and
that one feature wires exactly the old builder's graph of the feature alone
(tests/data/loop_graphs.json) when its configuration is present, and nothing of it when
it is absent; and the registry holds every step of drake_aerial/loop once."""

import importlib
import json
import pkgutil
from types import SimpleNamespace

import pytest
from pydrake.systems.framework import DiagramBuilder

import drake_aerial.loop
from drake_aerial.loop.builder import LoopBuilder
from drake_aerial.loop.registry import CLOSED_LOOP, build_loop
from drake_aerial.loop.step import Step, always
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import CascadeController
from drake_aerial.visualization.scene import start_meshcat
from loop_graphs import CASES, DATA, graph, stored

GOLDEN = json.loads(DATA.read_text())
CORE = tuple(step for step in CLOSED_LOOP if step.config is always)
FEATURES = {step.name: step for step in CLOSED_LOOP if step.config is not always}

#: feature -> (the case of it alone, the case of its absence on the same model).
ALONE = {
    "lag_compensation": ("alone_lag_compensation", "bare"),
    "disturbance": ("alone_disturbance", "bare"),
    "rotors": ("alone_rotors", "bare"),
    "compensation": ("alone_compensation", "bare"),
    "contact": ("alone_contact", "bare"),
    "force_task": ("alone_force_task", "bare"),
    "joint_stops": ("alone_joint_stops", "bare_inspector"),
    "meshcat": ("alone_meshcat", "bare"),
    "base_frame": ("alone_base_frame", "bare"),
    "sensing": ("alone_sensing", "bare"),
}


def _built(case: str, steps) -> dict:
    """The graph of case ``case`` built by ``steps`` only (in the registry's order)."""
    scenario_name, text, meshcat, _ = CASES[case]
    resolved = resolve(load_scenario(scenario_name=scenario_name, scenario_text=text))
    loop = LoopBuilder(DiagramBuilder(), resolved, make_controller=CascadeController,
                       meshcat=start_meshcat() if meshcat else None)
    loggers = build_loop(loop, [step for step in CLOSED_LOOP if step in steps])
    return graph(SimpleNamespace(diagram=loop.builder.Build(), loggers=loggers))


def _assert_golden(built: dict, case: str) -> None:
    golden = stored(GOLDEN, case)
    assert built["systems"] == golden["systems"]
    assert built["loggers"] == golden["loggers"]
    assert sorted(built["connections"]) == golden["connections"]


def test_every_feature_is_tested_alone():
    assert set(ALONE) == set(FEATURES)


@pytest.mark.parametrize("name", sorted(ALONE))
def test_a_feature_alone_wires_what_the_old_builder_wired(name):
    case, _ = ALONE[name]
    _assert_golden(_built(case, CORE + (FEATURES[name],)), case)


@pytest.mark.parametrize("name", sorted(ALONE))
def test_a_feature_whose_config_is_absent_adds_nothing(name):
    _, absent = ALONE[name]
    _assert_golden(_built(absent, CORE + (FEATURES[name],)), absent)


def test_the_core_alone_is_the_bare_loop():
    """The paper's blocks without any feature: the old builder's loop with every feature
    off (and the comparison fails on a feature's graph)."""
    _assert_golden(_built("bare", CORE), "bare")
    with pytest.raises(AssertionError):
        _assert_golden(_built("alone_disturbance", CORE), "alone_disturbance")


def test_the_registry_holds_every_step_of_the_loop_package_once():
    """Every Step a module of drake_aerial/loop defines (its add function is the
    module's) is in the registry, once."""
    defined = set()
    for module in pkgutil.iter_modules(drake_aerial.loop.__path__):
        name = f"drake_aerial.loop.{module.name}"
        defined |= {value for value in vars(importlib.import_module(name)).values()
                    if isinstance(value, Step) and value.add.__module__ == name}
    assert len(CLOSED_LOOP) == len(set(CLOSED_LOOP))
    assert defined == set(CLOSED_LOOP)
