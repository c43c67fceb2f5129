"""The near-miss class: a model file whose joint 1 axis passes a few cm from the base COM
loads with the offset and the weight's moment named (checked against Drake's own plant
of the file), `plan` prints them, the refusal comes only past max_joint1_offset; and with
the Remark 8 observers the controller, running on the class model (base COM moved onto
the axis), holds a constant end-effector pose: against the weight's moment (COM beside
the axis), the observer's torque estimate then the moment's closed form; and, with the
COM above the axis, with the observers slowed to 0.3 s (docs/results.md, "The near-miss
class")."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_aerial.cli import main
from drake_aerial.control.layouts import estimate_layout
from drake_aerial.model.model_file import ModelFile, load_model_file
from drake_aerial.model.plant import MODELS_DIR, StateLayout
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate
from drake_aerial.validation import BadInputError

URDF = MODELS_DIR / "paper_arm.urdf"
#: The hold: the paper's start (1.4 m and a tilt off the reference, joints at 0), a
#: constant pose, no disturbance and no model error; actuator lag and delay on.
HOLD = ("disturbance: {enabled: false}, uncertainty: {enabled: false}, "
        "trajectory: !WaypointTrajectory {times: [0.0, 10.0], "
        "positions: [[1.2, 0.0, 0.0], [1.2, 0.0, 0.0]], "
        "rpy: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}, initial_joints: [0.0, 0.0]")
#: Acceptance: the EE error at 10 s of the hold (m and rad).
HOLD_DURATION = 10.0  # s
BOUND = 1e-3
#: The observers' estimate at the end of the hold against the closed form: every tick's
#: residual sums momenta and forces of the size of the weight (m g = 19 N) and the
#: moment (0.74 N m), so its round-off is a few eps times 20 N, ~1e-14; the transient
#: has decayed by exp(-10 s / 0.05 s). 1e-12 leaves a factor 100 (measured: 3e-15).
ESTIMATE_TOLERANCE = 1e-12


def _variant(folder: Path, com) -> Path:
    """paper_arm.urdf with the base link's inertial origin at ``com`` (m, base frame);
    joint 1's axis is the base's y through its origin."""
    text = URDF.read_text()
    start = text.index('<link name="base">')
    end = text.index("</inertial>", start)
    base = text[start:end].replace('<origin xyz="0 0 0"/>',
                                   f'<origin xyz="{" ".join(repr(float(x)) for x in com)}"/>')
    assert base != text[start:end]
    path = folder / "paper_arm_near_miss.urdf"
    path.write_text(text[:start] + base + text[end:])
    return path


def _model_file(path: Path) -> str:
    return f"model_file: {{file: {path}, base_body: base, end_effector_frame: end_effector}}"


def _scenario(path: Path, text: str = ""):
    return load_scenario(scenario_name="paper_compensated", scenario_text=(
        f"{{{_model_file(path)}{', ' + text if text else ''}}}"))


def _drake_offset_and_moment(path: Path) -> tuple[float, float]:
    """The distance from the base COM to joint 1's axis and the base's weight times it,
    from Drake's plant of the file at q = 0."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(path))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    base = plant.GetBodyByName("base")
    joint = plant.GetJointByName("joint1")
    X_BJ = joint.frame_on_parent().CalcPose(context, base.body_frame())
    axis = X_BJ.rotation() @ joint.revolute_axis()
    com = base.CalcCenterOfMassInBodyFrame(context) - X_BJ.translation()
    distance = np.linalg.norm(com - (com @ axis) * axis)
    weight = base.get_mass(context) * np.linalg.norm(plant.gravity_field().gravity_vector())
    return float(distance), float(weight * distance)


@pytest.mark.parametrize("com", [(0.05, 0.0, 0.0), (0.0, 0.0, 0.05), (0.03, 0.02, -0.04)])
def test_the_resolved_model_names_the_offset_and_the_weights_moment(tmp_path, com):
    path = _variant(tmp_path, com)
    loaded = resolve(_scenario(path)).model.loaded
    distance, moment = _drake_offset_and_moment(path)
    # Both sides compose the same parsed poses: round-off of a few operations on 0.05 m.
    assert abs(loaded.joint1_offset - distance) <= 1e-15
    assert abs(loaded.gravity_moment - moment) <= 1e-14 * moment
    (note,) = [line for line in resolve(_scenario(path)).notes() if "joint 1's axis" in line]
    assert f"{100 * distance:.2f} cm" in note and f"{moment:.2g} N m" in note, note


def test_plan_prints_the_offset_and_the_moment(tmp_path, capsys):
    path = _variant(tmp_path, (0.0, 0.0, 0.05))
    distance, moment = _drake_offset_and_moment(path)
    out = tmp_path / "plan"
    assert main(["plan", "--scenario_name", "paper", "--out", str(out), "--scenario_text",
                 f"{{{_model_file(path)}, duration: 0.5}}"]) == 0
    printed = capsys.readouterr().out.splitlines()
    (line,) = [line for line in printed if "joint 1's axis passes" in line]
    assert line.strip() == (
        f"joint 1's axis passes {100 * distance:.2f} cm from the base COM: the controller's "
        f"base COM is moved onto it; the weight leaves a moment of up to {moment:.2g} N m "
        "to feedback")
    assert (out / "plan.csv").exists()


def test_refused_only_past_the_documented_bound(tmp_path):
    """ModelFile's default max_joint1_offset is the 0.15 m the user guide states: a COM
    0.149 m from the axis loads, 0.151 m is refused with both numbers."""
    assert ModelFile().max_joint1_offset == 0.15
    guide = (Path(__file__).resolve().parent.parent / "docs" / "user_guide.md").read_text()
    assert "max_joint1_offset: 0.15 " in guide
    fields = dict(base_body="base", end_effector_frame="end_effector")
    inside = load_model_file(ModelFile(file=str(_variant(tmp_path, (0.0, 0.0, 0.149))),
                                       **fields))
    assert inside.joint1_offset == pytest.approx(0.149, rel=1e-14)
    with pytest.raises(BadInputError, match=r"passes 0\.151 m from the base COM, beyond "
                                            r"model_file\.max_joint1_offset = 0\.15 m"):
        load_model_file(ModelFile(file=str(_variant(tmp_path, (0.0, 0.0, 0.151))), **fields))


def _hold(path: Path, text: str = ""):
    scenario = _scenario(path, f"{HOLD}, duration: {HOLD_DURATION}"
                         + (f", {text}" if text else ""))
    result = simulate(scenario)
    values = metrics(result, time_series(result))
    assert not values["diverged"]
    assert values["ee_position_error_final_m"] <= BOUND, values["ee_position_error_final_m"]
    assert values["ee_attitude_error_final_rad"] <= BOUND, values["ee_attitude_error_final_rad"]
    return result


def test_the_observers_hold_the_pose_against_the_weights_moment(tmp_path):
    """COM 5 cm beside the axis (along the base's x), the shipped 0.05 s observers: the
    EE error at 10 s within 1e-3, and the estimate is what the class model lacks: no
    force (the weight is the model's), the torque delta x R_WB^T m_b g on the base (the
    weight at the true COM, about C), none on the joints."""
    com = np.array([0.05, 0.0, 0.0])
    path = _variant(tmp_path, com)
    result = _hold(path)
    parameters = resolve(_scenario(path)).parameters
    n = parameters.n
    x = result.logs["plant_state"][1][-1]
    q = StateLayout(n).q(x)
    R_WB = RotationMatrix(Quaternion(q[:4] / np.linalg.norm(q[:4]))).matrix()
    weight_W = np.array([0.0, 0.0, -parameters.base.mass * parameters.gravity])
    estimate = np.asarray(result.logs["wrench_estimate"][1][-1])
    layout = estimate_layout(n)
    expected = np.zeros(layout.size)
    expected[layout.slice("tau_hat")][:3] = np.cross(com, R_WB.T @ weight_W)
    np.testing.assert_allclose(estimate, expected, rtol=0.0, atol=ESTIMATE_TOLERANCE)
    assert abs(expected[layout.offset("tau_hat") + 1]) == pytest.approx(
        0.05 * parameters.base.mass * parameters.gravity, rel=1e-6)   # the base stays level


def test_slowed_observers_hold_the_pose_with_the_com_above_the_axis(tmp_path):
    """COM 5 cm above the axis: no moment at level, but the class model lacks the true
    base's coupling m_b (R delta)x; with the observers at 0.3 s the hold converges (at
    0.05 s the force estimate runs into its bound, at 0.2 s a 10 Hz cycle of a few mm
    remains; docs/results.md)."""
    _hold(_variant(tmp_path, (0.0, 0.0, 0.05)), "compensation: {time_constant: 0.3}")
