"""Joint stops (off by default): the spring-damper's torque, and a joint the controller
drives against a stop held within the stated overshoot."""

import json

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.model.joint_stops import JointStopConfig, stop_torques
from drake_aerial.model.plant import MODELS_DIR

from helpers import PACKAGE_GAINS

URDF = (MODELS_DIR / "paper_arm.urdf").read_text()
#: The stated overshoot of the default stops (JointStopConfig's comment).
OVERSHOOT = 0.02


def test_the_stop_pushes_back_beyond_a_limit_only():
    lower, upper = np.array([-1.0, -1.0, -1.0, -np.inf]), np.array([1.0, 1.0, 1.0, np.inf])
    tau = stop_torques([1.1, 0.5, -1.2, 50.0], [0.3, 9.0, 0.1, 9.0], lower, upper, 100.0, 2.0)
    np.testing.assert_allclose(tau, [-10.6, 0.0, 19.8, 0.0])
    # Returning fast: the damper would pull it out; the stop gives nothing instead.
    assert stop_torques([1.01], [-5.0], [-1.0], [1.0], 100.0, 2.0)[0] == 0.0


def _run(tmp_path, name, stops: str) -> dict:
    """paper_urdf with joint 2 limited to [-0.1, 0.3], starting inside at 0.2, its
    reference at 0.45 (the controller drives it against the upper limit), 1.5 s logged
    every 0.5 ms (a stop's bounce is shorter than the default 10 ms)."""
    text = URDF.replace('<limit lower="-1.5" upper="1.5"', '<limit lower="-0.1" upper="0.3"')
    (tmp_path / "arm.urdf").write_text(text)
    (tmp_path / "s.yaml").write_text(
        "s: {model_file: {file: arm.urdf, base_body: base, end_effector_frame: "
        f"end_effector}}, duration: 1.5, metrics_window_start: 0.5, log_period: 0.0005,"
        " initial_joints: [-0.5, 0.2], joint_references: [{value: 0.45}]"
        f", {PACKAGE_GAINS}"
        f"{stops}}}\n")
    out = tmp_path / name
    assert main(["simulate", "--scenario_file", str(tmp_path / "s.yaml"), "--scenario_name",
                 "s", "--out", str(out)]) == 0
    return json.loads((out / "metrics.json").read_text())["joint_limits"][1]


def test_a_joint_driven_against_its_stop_stays_within_the_overshoot(tmp_path):
    free = _run(tmp_path, "free", "")
    held = _run(tmp_path, "held", ", joint_stops: {enabled: true}")
    assert free["max_excess_rad"] > 0.3
    assert held["left_limits"] and held["max_excess_rad"] < OVERSHOOT
    print(f"overshoot {held['max_excess_rad']:.4g} rad (without stops "
          f"{free['max_excess_rad']:.3g})")


def test_stops_need_limits_and_sane_numbers(capsys):
    assert main(["plan", "--scenario_text", "{joint_stops: {enabled: true}}", "--out",
                 "/nonexistent/x"]) == 2
    assert "joint_stops needs joints with limits" in capsys.readouterr().err
    with pytest.raises(Exception, match="joint_stops.stiffness"):
        JointStopConfig(stiffness=-1.0).validate()
