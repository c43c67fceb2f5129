"""The README's Python example runs as written and reproduces `simulate`'s metrics."""

import re
from pathlib import Path

import numpy as np

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate

README = Path(__file__).resolve().parent.parent / "README.md"
TIMING = ("wall_time_s", "realtime_factor")


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def yaml_blocks() -> list[str]:
    return re.findall(r"```yaml\n(.*?)```", README.read_text(), flags=re.S)


def test_the_readme_example_reproduces_simulate(tmp_path, monkeypatch, capsys):
    block = python_blocks()[0]
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(block, "README.md", "exec"), namespace)
    assert "EE position error RMS" in capsys.readouterr().out
    assert (tmp_path / "closed_loop.dot").read_text().startswith("digraph")
    example = namespace["values"]
    result = simulate(namespace["scenario"])
    reference = metrics(result, time_series(result))
    for key in TIMING:
        example.pop(key), reference.pop(key)
    assert example == reference
    np.testing.assert_array_equal(namespace["log"].data().T, result.logs["plant_state"][1])


def test_the_piecewise_pose_example_converges_as_its_knots_in_a_scenario_do(capsys):
    """The README's PiecewisePose example, against the same knots given as a
    !DrakeTrajectory (Drake's cubic spline at rest at the ends and its slerp)."""
    namespace = {}
    exec(compile(python_blocks()[1], "README.md", "exec"), namespace)
    assert "EE error at 6 s" in capsys.readouterr().out
    example = namespace["values"]
    assert example["ee_position_error_final_m"] < 1e-4
    assert example["ee_attitude_error_final_rad"] < 1e-4
    poses = namespace["poses"]
    knots = ("{duration: 6.0, metrics_window_start: 4.0, trajectory: !DrakeTrajectory {"
             f"times: {namespace['times']}, positions: "
             f"{[pose.translation().tolist() for pose in poses]}, quaternions: "
             f"{[pose.rotation().ToQuaternion().wxyz().tolist() for pose in poses]}}}}}")
    scenario = load_scenario(scenario_name="paper_nominal", scenario_text=knots)
    result = simulate(scenario)
    reference = metrics(result, time_series(result))
    for key in TIMING:
        example.pop(key), reference.pop(key)
    assert example == reference


def test_the_readme_knots_scenario_loads(tmp_path):
    (block,) = [b for b in yaml_blocks() if "!DrakeTrajectory" in b]
    path = tmp_path / "scenarios.yaml"
    path.write_text(block)
    scenario = load_scenario(filename=path, scenario_name="my_knots")
    pose, _ = scenario.flat_output()
    assert pose.end_time() == scenario.duration
