"""The controller's base frame C and the plant's base frame B: the state conversion
against MultibodyPlant's own kinematics, and a model file whose base frame is off the
base COM flying exactly as the same robot written with its frame at the COM."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.parsing import Parser
from pydrake.multibody.tree import JacobianWrtVariable

from pydrake.common.eigen_geometry import Quaternion

from drake_aerial.experiments.plan_outputs import scenario_plan
from drake_aerial.model.base_frame import state_of_b, state_of_c
from drake_aerial.model.plant import MODELS_DIR, StateLayout
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.outputs import time_series
from drake_aerial.simulation.run import simulate

URDF = MODELS_DIR / "paper_arm.urdf"
#: The base COM in the shifted file's base frame (m).
OFFSET = np.array([0.03, -0.01, 0.02])


def _shifted_urdf(folder: Path) -> Path:
    """paper_arm.urdf with the base link's frame moved by -OFFSET: its inertial, visual
    and joint 1 at OFFSET, the same robot."""
    text = URDF.read_text()
    xyz = " ".join(repr(float(x)) for x in OFFSET)
    base_start = text.index('<link name="base">')
    base_end = text.index("</link>", base_start)
    base = text[base_start:base_end].replace('<origin xyz="0 0 0"/>', f'<origin xyz="{xyz}"/>')
    base = base.replace("<visual>", f'<visual>\n      <origin xyz="{xyz}"/>', 1)
    text = text[:base_start] + base + text[base_end:]
    joint_start = text.index('<joint name="joint1"')
    joint_end = text.index("</joint>", joint_start)
    joint = text[joint_start:joint_end].replace('<origin xyz="0 0 0"/>',
                                                f'<origin xyz="{xyz}"/>')
    assert joint != text[joint_start:joint_end] and base != text[base_start:base_end]
    path = folder / "paper_arm_shifted.urdf"
    path.write_text(text[:joint_start] + joint + text[joint_end:])
    return path


def test_the_state_of_c_is_the_plants_kinematics_of_the_point():
    """p_WC and v_WC against MultibodyPlant's position and translational Jacobian of the
    point p_BC of the base, at random states; the inverse restores the state."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(URDF))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    base = plant.GetBodyByName("base").body_frame()
    rng = np.random.default_rng(4)
    n, world = 2, plant.world_frame()
    for _ in range(5):
        q = np.concatenate([rng.normal(size=4), rng.normal(size=3), rng.normal(size=n)])
        q[:4] /= np.linalg.norm(q[:4])
        x = np.concatenate([q, rng.normal(size=StateLayout(n).velocities.size)])
        plant.SetPositionsAndVelocities(context, x)
        p_BC = rng.normal(size=3) * 0.1
        p_WC = plant.CalcPointsPositions(context, base, p_BC, world).ravel()
        J = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kV, base, p_BC, world, world)
        x_C = state_of_c(x, p_BC, n)
        layout = StateLayout(n)
        q_C, v_C = layout.q(x_C), layout.v(x_C)
        np.testing.assert_allclose(layout.positions.block(q_C, "p_WB"), p_WC, atol=1e-14)
        np.testing.assert_allclose(layout.velocities.block(v_C, "v_WB_W"), J @ StateLayout(n).v(x),
                                   atol=1e-13)
        np.testing.assert_array_equal(layout.positions.block(q_C, "r"), q[7:])
        np.testing.assert_allclose(state_of_b(x_C, p_BC, n), x, atol=1e-14)


def _run(scenario):
    result = simulate(scenario)
    series = time_series(result)
    return result, series


def test_a_base_frame_off_the_com_flies_as_the_same_robot_at_the_com(tmp_path):
    """paper_urdf and the same robot with its base link frame 3.7 cm off the COM (the
    start moved with it): the plant's state differs by the frame's offset only, and the
    end effector's path and every input are the same, to the accuracy of the error-
    controlled integrator (1e-9 relative here)."""
    accurate = ("simulator_config: {integration_scheme: runge_kutta3, use_error_control: "
                "true, accuracy: 1.0e-9, max_step_size: 0.0009765625}, duration: 0.5")
    reference = load_scenario(scenario_name="paper_urdf", scenario_text="{" + accurate + "}")
    start = np.asarray(reference.initial_base_position) - reference.initial_rotation() @ OFFSET
    shifted = load_scenario(scenario_name="paper_urdf", scenario_text=(
        "{" + accurate + f", model_file: {{file: {_shifted_urdf(tmp_path)}, base_body: base, "
        f"end_effector_frame: end_effector}}, initial_base_position: {start.tolist()}}}"))
    resolved = resolve(shifted)
    np.testing.assert_allclose(resolved.p_BC, OFFSET, atol=1e-15)
    assert resolve(reference).p_BC is None
    assert resolved.notes() == [
        "the controller's base frame is the file's moved onto the base COM, by "
        "(0.03, -0.01, 0.02) m"]
    (a, series_a), (b, series_b) = _run(reference), _run(shifted)
    assert not a.diverged and not b.diverged
    np.testing.assert_allclose(series_b["p_WE"], series_a["p_WE"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(series_b["command"], series_a["command"], rtol=0,
                               atol=1e-5 * np.abs(series_a["command"]).max())
    # The logs keep the file's base frame: B's origin, OFFSET from the COM.
    p_WC_b = series_b["p_WB"] + np.einsum("kij,j->ki", series_b["R_WB"], OFFSET)
    np.testing.assert_allclose(p_WC_b, series_a["p_WB"], rtol=0, atol=1e-6)
    assert np.abs(series_b["p_WB"] - series_a["p_WB"]).max() > 0.9 * np.linalg.norm(OFFSET)


def test_the_plan_gives_the_files_base_frame(tmp_path):
    """plan.csv's base origin is the file's base frame: the shifted file's plan rows are
    the reference's moved by -R_WB OFFSET, its velocities by -w x (R_WB OFFSET)."""
    reference = load_scenario(scenario_name="paper_urdf", scenario_text="{duration: 0.3}")
    shifted = load_scenario(scenario_name="paper_urdf", scenario_text=(
        f"{{duration: 0.3, model_file: {{file: {_shifted_urdf(tmp_path)}, base_body: base, "
        "end_effector_frame: end_effector}}"))
    a, b = scenario_plan(reference), scenario_plan(shifted)

    def get(plan, row, prefix):
        return row[[i for i, c in enumerate(plan.columns) if c.startswith(prefix)]]
    for row_a, row_b in zip(a.data, b.data):
        R = Quaternion(get(a, row_a, "q_WB_")).rotation()
        w_W = R @ get(a, row_a, "w_WB_B_")
        np.testing.assert_allclose(get(b, row_b, "p_WB_"),
                                   get(a, row_a, "p_WB_") - R @ OFFSET, atol=1e-12)
        np.testing.assert_allclose(get(b, row_b, "v_WB_W_"),
                                   get(a, row_a, "v_WB_W_") - np.cross(w_W, R @ OFFSET),
                                   atol=1e-10)
        np.testing.assert_allclose(get(b, row_b, "F0_"), get(a, row_a, "F0_"), atol=1e-9)
