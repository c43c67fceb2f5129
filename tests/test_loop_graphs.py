"""The closed loop wires exactly the port graph the builder wired before it was split into
feature modules (tests/loop_graphs.py, tests/data/loop_graphs.json): every shipped
scenario, each optional feature alone and its interactions, and the quadrotor baseline."""

import json

import pytest

from drake_aerial.scenario import scenario_names
from loop_graphs import CASES, DATA, QUADROTOR, build_case, graph, stored

GOLDEN = json.loads(DATA.read_text())


def test_every_shipped_scenario_has_a_golden_graph():
    assert set(scenario_names()) | set(CASES) | {QUADROTOR} == set(GOLDEN)


@pytest.mark.parametrize("name", scenario_names() + list(CASES) + [QUADROTOR])
def test_the_graph_is_the_golden_one(name):
    built, golden = graph(build_case(name)), stored(GOLDEN, name)
    assert built["systems"] == golden["systems"]
    assert built["loggers"] == golden["loggers"]
    assert set(built["connections"]) - set(golden["connections"]) == set()
    assert set(golden["connections"]) - set(built["connections"]) == set()


def test_the_comparison_sees_a_changed_wire():
    """The golden graphs can fail: a case's graph is not its base's."""
    for name in ("alone_joint_stops", "no_lag_compensation", "observer_source"):
        base = CASES[name][3]
        assert stored(GOLDEN, name)["connections"] != stored(GOLDEN, base)["connections"]
