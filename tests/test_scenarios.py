"""Every shipped scenario works in every subcommand (short runs), and the closed loop of
each is checked against what its description promises."""

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.scenario import load_scenario, scenario_names
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate

SHIPPED = scenario_names()
SLOW = os.environ.get("DRAKE_AERIAL_SLOW_TESTS") == "1"


USER_GUIDE = Path(__file__).resolve().parent.parent / "docs" / "user_guide.md"


def documented_scenarios(text: str) -> list:
    """The first column (names in backticks) of the first table under the user guide's
    "## Scenarios" heading."""
    section = text.split("\n## Scenarios\n", 1)[1].split("\n## ", 1)[0]
    names, started = [], False
    for line in section.splitlines():
        if not line.startswith("|"):
            if started:
                break
            continue
        started = True
        first = line.strip("|").split("|")[0].strip()
        if first == "name" or set(first) <= set("-: "):   # the header and its rule
            continue
        names.append(first.strip("`"))
    return names


def test_the_user_guides_table_lists_exactly_the_shipped_scenarios():
    documented = documented_scenarios(USER_GUIDE.read_text())
    assert len(set(documented)) == len(documented), documented
    assert sorted(documented) == sorted(SHIPPED)


def test_the_table_reader_reads_a_table():
    """The reader above can fail: it reads the names of the section's first table."""
    text = ("# Guide\n\n## Scenarios\n\nSome text.\n\n| name | what |\n|---|---|\n"
            "| `a` | one |\n| `b` | two |\n\nAfter.\n\n| `c` | not it |\n\n## Next\n"
            "| `d` | no |\n")
    assert documented_scenarios(text) == ["a", "b"]


#: Shipped scenarios whose plain interpolation is singular on purpose: `plan` refuses
#: them (exit 2, one line); `plan --optimize` plans them (tests/test_optimize.py).
SINGULAR_AS_INTERPOLATED = {"steep_waypoints": "the net force F_d - m g passes through zero"}


@pytest.mark.parametrize("name", SHIPPED)
def test_simulate_plan_and_diagram_exit_0(tmp_path, capsys, name):
    # (A short run: the steep descent's plain interpolation reaches its singularity at
    # 2.9 s, and its closed loop diverges before, at 1.7 s: tests/test_optimize.py.)
    short = "{duration: 0.3, metrics_window_start: 0.1}"
    assert main(["simulate", "--scenario_name", name, "--scenario_text", short,
                 "--out", str(tmp_path / "sim")]) == 0
    values = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    assert values["diverged"] is False
    capsys.readouterr()
    code = main(["plan", "--scenario_name", name, "--out", str(tmp_path / "plan")])
    if name in SINGULAR_AS_INTERPOLATED:
        lines = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(lines) == 1, lines
        assert SINGULAR_AS_INTERPOLATED[name] in lines[0]
        assert not (tmp_path / "plan").exists()
    else:
        assert code == 0
    assert main(["diagram", "--scenario_name", name, "--no_svg",
                 "--out", str(tmp_path / "diagram")]) == 0
    assert main(["sweep", "--scenario_name", name, "--scenario_text", short, "--seeds", "1",
                 "--jobs", "1", "--out", str(tmp_path / "sweep")]) == 0


def _run(name, text="{}"):
    result = simulate(load_scenario(scenario_name=name, scenario_text=text))
    return metrics(result, time_series(result))


def test_three_joint_nominal_converges():
    # Lag, delay, disturbance and model error off: the law alone, from the initial offset.
    values = _run("three_joint", "{actuators: {lag_enabled: false, delay_enabled: false}, "
                  "disturbance: {enabled: false}, uncertainty: {enabled: false}, "
                  "controller: {ki: [0.0, 0.0, 0.0], ki_r: [0.0], lag_compensation_lead: 0.0},"
                  " duration: %g, metrics_window_start: 0.0}" % (10.0 if SLOW else 4.0))
    assert not values["diverged"]
    bound = 1e-4 if SLOW else 1e-2
    assert values["ee_position_error_final_m"] < bound
    assert values["ee_attitude_error_final_rad"] < bound


@pytest.mark.skipif(not SLOW, reason="10 s runs: set DRAKE_AERIAL_SLOW_TESTS=1")
def test_three_joint_stays_bounded_under_the_papers_perturbations():
    values = _run("three_joint")
    assert not values["diverged"]
    assert values["ee_position_error_rms_m"] < 0.05
    assert values["ee_attitude_error_rms_rad"] < math.radians(6.0)


def test_scenario_from_python_with_numpy_values():
    scenario = load_scenario(scenario_name="paper_nominal",
                             scenario_text="{duration: 0.05}")
    scenario.initial_joints = np.array([-0.5, 0.5])
    scenario.random_seed = np.int64(7)
    scenario.duration = np.float32(0.05)
    result = simulate(scenario)
    assert result.closed_loop.scenario.random_seed == 7 and not result.diverged
