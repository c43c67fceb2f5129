"""The shipped xacro example, as its authors would publish a robot, through the commands
with its own defaults: simulate, plan, sweep and compare exit 0 and do not diverge
(compare's baseline holds the wrist, which rolls out of the arm's plane, starts both
platforms level and flies the ideal wrench)."""

import json

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.scenario import load_scenario, resolve

SHORT = "{duration: 1.0, metrics_window_start: 0.5}"


def test_it_takes_the_robots_own_defaults():
    resolved = resolve(load_scenario(scenario_name="hexarotor_arm"))
    notes = resolved.notes()
    assert any(note.startswith("lumped 10 bodies") for note in notes)
    assert any(note.startswith("welded 6 joints") for note in notes)
    assert any(note.startswith("no gains given") for note in notes)
    assert any(note.startswith("no start given") for note in notes)
    assert resolved.platform.count == 6 and resolved.p_BC is not None
    # The gains: the paper's scaled (the locked law's per unit mass kept).
    paper = load_scenario(scenario_name="paper").controller
    assert resolved.scenario.controller.kp == paper.kp
    assert resolved.scenario.controller.k_xi != paper.k_xi
    # The start is on the reference: the plan's first row is the start.
    from drake_aerial.experiments.plan_outputs import scenario_plan
    plan = scenario_plan(load_scenario(scenario_name="hexarotor_arm",
                                       scenario_text="{duration: 0.02}"))
    start = resolved.scenario
    np.testing.assert_allclose(plan.block("p_WB_")[0], start.initial_base_position,
                               atol=1e-9)
    np.testing.assert_allclose(plan.block("r_")[0], start.initial_joints, atol=1e-9)


@pytest.mark.parametrize("command", [
    ["simulate", "--scenario_text", SHORT],
    ["plan", "--scenario_text", "{duration: 2.0}"],
    ["sweep", "--seeds", "0,1", "--workers", "1", "--scenario_text", SHORT],
])
def test_the_commands_exit_0(command, tmp_path, capsys):
    out = tmp_path / "out"
    code = main([command[0], "--scenario_name", "hexarotor_arm", "--out", str(out),
                 *command[1:]])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    assert "no gains given" in printed.out or command[0] == "sweep"
    if command[0] == "simulate":
        metrics = json.loads((out / "metrics.json").read_text())
        assert metrics["diverged"] is False
        assert np.isfinite(metrics["ee_position_error_rms_m"])


def test_compare_flies_both_platforms_and_says_what_the_baseline_changes(tmp_path, capsys):
    """compare on the robot's own defaults exits 0 with neither platform diverged; one
    line says the baseline holds the wrist (it rolls about the arm, base x, not about
    joint 1's axis, base y) at its reference's 0 rad, one that both start level (the
    robot's own start tilts joint 1's axis 7.7 deg), one that the baseline flies the
    ideal wrench, not the hexarotor's tilted rotors."""
    out = tmp_path / "c"
    code = main(["compare", "--scenario_name", "hexarotor_arm", "--out", str(out),
                 "--scenario_text", SHORT])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    document = json.loads((out / "compare.json").read_text())
    # Flown, not merely undiverged: each end effector within the screw's radius of its
    # reference over [0.5, 1] s (through the tilted rotors the baseline's was 0.6 m off
    # by 0.2 s, and 178 m RMS over the run, with the divergence monitor silent).
    radius = resolve(load_scenario(scenario_name="hexarotor_arm")).scenario.trajectory.radius
    for values in document["platforms"].values():
        assert values["diverged"] is False and values["sim_time_s"] == 1.0
        assert values["ee_position_error_max_m"] < radius
    lines = printed.out.splitlines()
    (held,) = [line for line in lines if "baseline holds" in line]
    assert "joint 3 (wrist_roll) at 0 rad (axis (1, 0, 0))" in held
    assert "joint 1's axis (0, 1, 0)" in held
    (level,) = [line for line in lines if "start level" in line]
    assert "7.66 deg from horizontal" in level
    (wrench,) = [line for line in lines if "ideal wrench" in line]
    assert "6 rotors" in wrench
    # The same lines in compare.json and above compare.md's table.
    assert sorted(document["notes"]) == sorted(line.strip() for line in (held, level, wrench))
    table = (out / "compare.md").read_text()
    assert all(f"- {note}\n" in table for note in document["notes"])
