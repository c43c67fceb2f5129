"""`drake-aerial plan`: outputs, columns, and bad input (one line, exit 2, no file)."""

import csv
import subprocess
import sys

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.model.parameters import paper_parameters
from drake_aerial.planning.plan import plan_columns

REQUIRED = ["t", "p_WB_x", "p_WB_y", "p_WB_z", "q_WB_w", "q_WB_x", "q_WB_y", "q_WB_z",
            "r_1", "r_2", "w_WB_B_x", "w_WB_B_y", "w_WB_B_z", "v_WB_W_x", "v_WB_W_y",
            "v_WB_W_z", "rdot_1", "rdot_2", "F0_z1", "F0_z1perp", "tau0_x", "tau0_y",
            "tau0_z", "tau_r_1", "tau_r_2", "margin_tilt", "margin_force"]


def test_plan_writes_csv_and_png(tmp_path, capsys):
    assert main(["plan", "--out", str(tmp_path), "--scenario_text", "{duration: 1.0}"]) == 0
    printed = capsys.readouterr().out
    assert "min margin_tilt" in printed and "peak |F0_z1perp|" in printed
    with open(tmp_path / "plan.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][:len(REQUIRED)] == REQUIRED
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (101, len(REQUIRED))
    np.testing.assert_allclose(data[:, 0], 0.01 * np.arange(101), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(data[:, 4:8], axis=1), 1.0, atol=1e-12)
    # The base is above the force singularity and the tilt singularity throughout.
    assert data[:, -1].min() > 0 and data[:, -2].min() > 0
    # margin_force is |(F_d - m g) x R0 z1| / |F_d - m g| = F0_z1perp / |F0|.
    F0 = data[:, [REQUIRED.index("F0_z1"), REQUIRED.index("F0_z1perp")]]
    np.testing.assert_allclose(data[:, -1], F0[:, 1] / np.linalg.norm(F0, axis=1), rtol=1e-9)
    assert (tmp_path / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plan_columns_follow_n():
    assert plan_columns(paper_parameters().n) == REQUIRED


def _run(tmp_path, *args):
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "drake_aerial.cli", "plan", "--out",
                             str(out), *args], capture_output=True, text=True, timeout=120)
    return result, out


# A screw whose attitude passes through R_t z1 = -z1 (link 1 pointing "through" joint 1's
# axis): with r2 = 0 and attitude exp(theta hat(e_x)), theta reaches pi at t = 1 s.
THROUGH_TILT = ("{trajectory: !ScrewTrajectory {attitude_axis: [1, 0, 0], "
                "attitude_rate: 3.141592653589793, attitude_phase: 0.0}, "
                "joint_references: [{value: 0.0}], duration: 2.0}")


def _force_parallel_to_z1_text() -> str:
    """A screw whose F_d - m g is parallel to R0 z1 at t = 0: the EE attitude is held at
    R = Ry(pi/4) Rz(-pi/2), so R0 z1 = R z1 = (-1, 0, 1)/sqrt(2), and the centripetal
    acceleration at t = 0 is (-g, 0, 0), so F_d - m g = m (-g, 0, g)."""
    from pydrake.math import RotationMatrix

    from drake_aerial.math.so3 import log_so3
    R = (RotationMatrix.MakeYRotation(np.pi / 4) @ RotationMatrix.MakeZRotation(-np.pi / 2))
    xi = log_so3(R.matrix())
    angle = float(np.linalg.norm(xi))
    g = paper_parameters().gravity
    return ("{trajectory: !ScrewTrajectory {radius: 1.0, angular_rate: %r, climb_rate: 0.0,"
            " attitude_axis: %s, attitude_rate: 0.0, attitude_phase: %r},"
            " joint_references: [{value: 0.0}], duration: 1.0}"
            % (float(np.sqrt(g)), list(map(float, xi / angle)), angle))


def _custom(model: str) -> str:
    """A one-link custom model (so no joint references, one initial joint)."""
    return ("{custom_model: %s, joint_references: [], initial_joints: [0.0]}" % model)


@pytest.mark.parametrize("args, message", [
    (["--scenario_text", THROUGH_TILT], "Lemma 1 is singular at t=1 s"),
    (["--scenario_text", _force_parallel_to_z1_text()],
     "Theorem 1 is singular at t=0 s: (F_d - m g) is parallel to R0 z1"),
    (["--scenario_text", "{bogus_key: 1}"], "bogus_key"),
    (["--scenario_text", "{trajectory: !ScrewTrajectory {attitude_axis: [0, 0, 0]}}"],
     "attitude_axis"),
    (["--scenario_text", _custom("{base: {com: [0.01, 0, 0]}, links: [{}]}")],
     "joint 1 must sit at the base COM"),
    (["--scenario_text", _custom("{links: [{joint_axis: [0, -2, 0]}]}")],
     "links[0].joint_axis=[0.0, -2.0, 0.0] must be a unit vector"),
    (["--scenario_text", _custom("{links: [{joint_axis: [0, 0, 0]}]}")],
     "links[0].joint_axis=[0.0, 0.0, 0.0] must be a unit vector"),
    (["--scenario_text", _custom("{base: {mass: -1.5}, links: [{}]}")],
     "base.mass=-1.5 must be positive"),
    (["--time_step", "0"], "time_step=0.0 must be positive"),
    (["--time_step", "-0.01"], "time_step=-0.01 must be positive"),
    (["--scenario_name", "nope"], "no scenario 'nope'"),
])
def test_bad_input_exits_2_with_one_line_and_no_file(tmp_path, args, message):
    result, out = _run(tmp_path, *args)
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr
    assert not out.exists()
