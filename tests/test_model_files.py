"""Model files (URDF, SDFormat): the paper's class checked element by element (exit 2,
one line naming it, nothing written), the parameters read back equal to the generated
model's, one code path with the shipped models, and the joint-limit report."""

import json
import math

import numpy as np
import pytest

from drake_aerial.cli import main
from drake_aerial.model import sdf
from drake_aerial.model.model_file import ModelFile, load_model_file
from drake_aerial.model.parameters import paper_parameters, three_joint_parameters
from drake_aerial.model.plant import MODELS_DIR
from drake_aerial.scenario import Scenario, load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.outputs import joint_limit_report

from helpers import PACKAGE_GAINS

URDF = (MODELS_DIR / "paper_arm.urdf").read_text()
FIELDS = "base_body: base, end_effector_frame: end_effector"


def _scenario_file(tmp_path, model_text=URDF, name="arm.urdf", fields=FIELDS,
                   extra="") -> str:
    """A scenarios file beside the model file, naming it by a relative path."""
    if model_text is not None:
        (tmp_path / name).write_text(model_text)
    scenarios = tmp_path / "scenarios.yaml"
    scenarios.write_text(f"s: {{model_file: {{file: {name}, {fields}}}{extra}}}\n")
    return str(scenarios)


def _replace(old, new, text=URDF):
    assert text.count(old) == 1, old
    return text.replace(old, new)


LINK1_INERTIAL = '<origin xyz="0.0817 0 0"/>\n      <mass value="0.1"/>'
BASE_MASS = '<mass value="1.5"/>'
JOINT2_ORIGIN = '<origin xyz="0.1634 0 0"/>'
BRANCH = ('<link name="camera"><inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" '
          'ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>\n  <joint '
          'name="camera_mount" type="{kind}"><parent link="link1"/><child link="camera"/>'
          '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
          '</joint>\n</robot>')
JOINT2 = '<joint name="joint2" type="revolute">'

#: (model text, scenario fields, what the one line must say): every check of the
#: paper's class, and what this release takes of its geometry.
BAD_MODELS = {
    "missing_file": (None, FIELDS, "arm.urdf': does not exist"),
    "malformed_xml": (URDF[:len(URDF) // 2], FIELDS, "arm.urdf"),
    "not_a_model_file": ("hello", FIELDS, "arm.urdf"),
    "missing_base_body": (URDF, "base_body: frame, end_effector_frame: end_effector",
                          "model_file.base_body='frame': no such body"),
    "missing_end_effector_frame": (URDF, "base_body: base, end_effector_frame: tip",
                                   "model_file.end_effector_frame='tip': no such frame"),
    "missing_mesh": (_replace('<sphere radius="0.015"/>', '<mesh filename="meshes/tip.obj"/>'),
                     FIELDS, "tip.obj"),
    "unknown_mesh_package": (_replace('<sphere radius="0.015"/>',
                                      '<mesh filename="package://no_such_package/tip.obj"/>'),
                             FIELDS, "no_such_package"),
    "prismatic_joint": (_replace(JOINT2, '<joint name="joint2" type="prismatic">'), FIELDS,
                        "joint 'joint2' on the chain from 'base' to frame 'end_effector' is a "
                        "prismatic joint"),
    "ball_joint": (_replace('<joint name="joint2" type="revolute">\n    <parent link="link1"/>\n'
                            '    <child link="link2"/>\n    <origin xyz="0.1634 0 0"/>\n'
                            '    <axis xyz="0 -1 0"/>\n    <limit lower="-1.5" upper="1.5" '
                            'effort="10" velocity="10"/>\n  </joint>',
                            '<drake:joint name="joint2" type="ball"><parent link="link1"/>'
                            '<child link="link2"/><origin xyz="0.1634 0 0"/></drake:joint>'),
                   FIELDS, "joint 'joint2' on the chain from 'base' to frame 'end_effector' "
                           "is a ball_rpy joint"),
    "planar_joint": (_replace(JOINT2, '<joint name="joint2" type="planar">'), FIELDS,
                     "joint 'joint2' on the chain from 'base' to frame 'end_effector' is a "
                     "planar joint"),
    "second_free_body": (_replace("</robot>", '<link name="payload"><inertial><mass value='
                                  '"0.2"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" '
                                  'iyz="0" izz="1e-4"/></inertial></link>\n</robot>'),
                         FIELDS, "body 'payload' is a second free body"),
    "base_held_to_the_world": (_replace("</robot>", '<link name="world"/><joint name="pin" '
                                        'type="fixed"><parent link="world"/><child link='
                                        '"base"/></joint>\n</robot>'),
                               FIELDS, "joint 'pin' (weld) holds body 'base' to the world"),
    "joint1_axis_too_far_from_the_base_com": (
        _replace('<origin xyz="0 0 0"/>\n    <axis', '<origin xyz="0 0 0.2"/>\n    <axis'),
        FIELDS, "joint 'joint1': its axis passes 0.2 m from the base COM, beyond "
                "model_file.max_joint1_offset = 0.15 m"),
    "z1_perp_not_unit": (URDF, FIELDS + ", z1_perp: [0, 0, 2]",
                         "model_file.z1_perp=[0.0, 0.0, 2.0] must be a unit 3-vector"),
    "z1_perp_not_perpendicular": (URDF, FIELDS + ", z1_perp: [0, 1, 0]",
                                  "model_file.z1_perp=[0.0, 1.0, 0.0] is not perpendicular "
                                  "to z1 = (0, -1, 0), the axis of joint 'joint1'"),
    "zero_mass_link": (_replace(LINK1_INERTIAL, '<origin xyz="0.0817 0 0"/>\n      '
                                '<mass value="0"/>'), FIELDS, "link1"),
    "negative_mass": (_replace(BASE_MASS, '<mass value="-1.5"/>'), FIELDS, "arm.urdf"),
    "non_physical_inertia": (_replace('ixx="0.00001992"', 'ixx="0.001"'), FIELDS,
                             "link 'link1': "),
    "no_revolute_joint": (URDF, "base_body: base, end_effector_frame: base",
                          "no revolute joint between the base 'base' and frame 'base'"),
}


#: Geometry outside the generated class that is taken (docs/design.md, "Model files"):
#: each reads as parameters whose generated model is the file's
#: (tests/test_general_geometry.py checks the kernels and the plant on random ones).
GENERAL_MODELS = {
    "joint1_along_its_axis_from_the_com": _replace(
        '<origin xyz="0 0 0"/>\n    <axis', '<origin xyz="0 0.05 0"/>\n    <axis'),
    "link_com_off_its_axis": _replace('<origin xyz="0.11025 0 0"/>\n      <mass',
                                      '<origin xyz="0.11025 0.01 0"/>\n      <mass'),
    "next_joint_off_the_link_axis": _replace(JOINT2_ORIGIN, '<origin xyz="0.1634 0 0.02"/>'),
    "rotated_link_frame": _replace(JOINT2_ORIGIN, '<origin xyz="0.1634 0 0" rpy="0 0 0.3"/>'),
    "products_of_inertia": _replace('ixx="0.0294853" ixy="0"', 'ixx="0.0294853" ixy="0.001"'),
}


@pytest.mark.parametrize("case", sorted(GENERAL_MODELS))
def test_general_geometry_is_taken(tmp_path, case):
    from geometry_files import assert_generated_plant_is_the_files
    path = tmp_path / "arm.urdf"
    path.write_text(GENERAL_MODELS[case])
    loaded = load_model_file(ModelFile(file=str(path), base_body="base",
                                       end_effector_frame="end_effector"))
    assert loaded.parameters != paper_parameters()
    assert_generated_plant_is_the_files(loaded)


#: What was refused before lumping, welding and the controller's base frame C, now taken
#: (tests/test_real_model_files.py checks random files of the real kind): the file's
#: text, and the one note the loading reports.
TAKEN_MODELS = {
    "branch_with_mass": (_replace("</robot>", BRANCH.format(kind="fixed")),
                         "lumped 1 body (0.05 kg): camera into link1"),
    "branch_joint": (_replace("</robot>", BRANCH.format(kind="revolute")),
                     "welded 1 joint off the arm at their zero position: camera_mount"),
    "mass_welded_on_the_chain": (
        _replace('<link name="end_effector">', '<link name="end_effector"><inertial><mass '
                 'value="0.02"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" '
                 'izz="1e-6"/></inertial>'), "lumped 1 body (0.02 kg): end_effector into link2"),
    "joint_damping": (_replace(JOINT2, JOINT2 + '<dynamics damping="0.1"/>'),
                      "joint damping kept in the plant, left to feedback: joint2 0.1 N m s/rad"),
}


@pytest.mark.parametrize("case", sorted(TAKEN_MODELS))
def test_lumped_welded_and_damped_files_are_taken(tmp_path, case):
    """The generated model of the lumped parameters is the file's plant (its joints off
    the arm welded), to round-off: lumping a weld is exact."""
    from geometry_files import assert_generated_plant_is_the_files
    text, note = TAKEN_MODELS[case]
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    loaded = load_model_file(ModelFile(file=str(path), base_body="base",
                                       end_effector_frame="end_effector"))
    assert note in loaded.notes(contact=False)
    assert loaded.p_BC == (0.0, 0.0, 0.0) and loaded.joint1_offset == 0.0
    assert_generated_plant_is_the_files(loaded)


@pytest.mark.parametrize("origin, p_BC, offset", [
    ('<origin xyz="0 0 0.05"/>\n    <axis', (0.0, 0.0, 0.05), 0.05),  # joint 1 below the COM
    ('<origin xyz="0 0.03 0"/>\n    <axis', (0.0, 0.0, 0.0), 0.0),    # along its axis
])
def test_joint1_off_the_base_com(tmp_path, origin, p_BC, offset):
    """Joint 1's axis 5 cm from the base COM (refused before): C is the axis' point
    nearest the COM, the weight's moment m g d is reported."""
    path = tmp_path / "arm.urdf"
    path.write_text(_replace('<origin xyz="0 0 0"/>\n    <axis', origin))
    loaded = load_model_file(ModelFile(file=str(path), base_body="base",
                                       end_effector_frame="end_effector"))
    assert loaded.p_BC == pytest.approx(p_BC, abs=1e-15)
    assert loaded.joint1_offset == pytest.approx(offset, rel=1e-15)
    assert loaded.gravity_moment == pytest.approx(1.5 * 9.81 * offset, rel=1e-15)
    parameters = loaded.parameters
    assert parameters.base == paper_parameters().base and parameters.links[1:] == (
        paper_parameters().links[1:])


def test_base_frame_off_the_base_com(tmp_path):
    """The base COM 1 cm along x from the base frame's origin, joint 1 (along y) through
    the origin (refused before): the axis passes 1 cm from the COM; C is the origin."""
    path = tmp_path / "arm.urdf"
    path.write_text(_replace('<origin xyz="0 0 0"/>\n      <mass value="1.5"/>',
                             '<origin xyz="0.01 0 0"/>\n      <mass value="1.5"/>'))
    loaded = load_model_file(ModelFile(file=str(path), base_body="base",
                                       end_effector_frame="end_effector"))
    assert loaded.p_BC == (0.0, 0.0, 0.0) and loaded.joint1_offset == pytest.approx(0.01)
    assert loaded.notes(contact=False) == [
        "joint 1's axis passes 1.00 cm from the base COM: the controller's base COM is "
        "moved onto it; the weight leaves a moment of up to 0.15 N m to feedback"]
    assert loaded.parameters == paper_parameters()


@pytest.mark.parametrize("case", sorted(BAD_MODELS))
def test_bad_model_file_exits_2_with_one_line(tmp_path, capsys, case):
    text, fields, expected = BAD_MODELS[case]
    scenarios = _scenario_file(tmp_path, text, fields=fields)
    out = tmp_path / "out"
    code = main(["simulate", "--scenario_file", scenarios, "--scenario_name", "s",
                 "--out", str(out)])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert expected in lines[0] and "Traceback" not in err, lines[0]
    assert not out.exists()


def test_a_file_that_is_not_urdf_or_sdformat(tmp_path, capsys):
    scenarios = _scenario_file(tmp_path, URDF, name="arm.xml")
    assert main(["plan", "--scenario_file", scenarios, "--scenario_name", "s",
                 "--out", str(tmp_path / "out")]) == 2
    assert "this release reads URDF (.urdf) and SDFormat (.sdf)" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_shipped_urdf_reads_as_the_paper_model():
    loaded = load_model_file(ModelFile(file="package://drake_aerial/paper_arm.urdf",
                                       base_body="base", end_effector_frame="end_effector"))
    assert loaded.parameters == paper_parameters()  # exactly
    assert loaded.names.joints == ("joint1", "joint2")
    assert [(limit.lower, limit.upper) for limit in loaded.joint_limits] == [
        (-math.inf, math.inf), (-1.5, 1.5)]


def test_the_generated_sdformat_reads_back_as_its_parameters(tmp_path):
    path = tmp_path / "three_joint.sdf"
    path.write_text(sdf.to_sdf(three_joint_parameters()))
    loaded = load_model_file(ModelFile(file=str(path), base_body=sdf.BASE_BODY,
                                       end_effector_frame=sdf.END_EFFECTOR_FRAME))
    assert loaded.parameters == three_joint_parameters()


def _numbers(values, path=""):
    """{dotted path: value} of the metrics' numbers, timings left out."""
    if isinstance(values, dict):
        items = values.items()
    elif isinstance(values, list):
        items = ((f"[{i}]", v) for i, v in enumerate(values))
    else:
        return {path: values}
    found = {}
    for key, value in items:
        if key not in ("wall_time_s", "realtime_factor", "joint_limits"):
            found.update(_numbers(value, f"{path}.{key}"))
    return found


def test_simulate_on_the_urdf_gives_the_papers_metrics(tmp_path):
    """One code path: the paper's model as a URDF and as the shipped SDFormat, the
    whole 10 s run with every perturbation on (measured: within 1e-14 relative)."""
    metrics = {}
    for name in ("paper", "paper_urdf"):
        assert main(["simulate", "--scenario_name", name, "--out", str(tmp_path / name)]) == 0
        metrics[name] = _numbers(json.loads((tmp_path / name / "metrics.json").read_text()))
    assert metrics["paper"].keys() == metrics["paper_urdf"].keys()
    for key, value in metrics["paper"].items():
        other = metrics["paper_urdf"][key]
        if isinstance(value, float):
            assert other == pytest.approx(value, rel=1e-12, abs=1e-300), key
        else:
            assert other == value, key


def test_joint_limit_report_against_the_logged_joints(tmp_path, capsys):
    # Joint 2 limited to [-0.1, 0.3] rad: the paper's run leaves that (r2 reaches 0.78).
    # A gain given (the ControllerConfig default) keeps the scenario's own screw and start,
    # not the robot's defaults (which keep the joints inside their limits).
    text = _replace('<limit lower="-1.5" upper="1.5"', '<limit lower="-0.1" upper="0.3"')
    scenarios = _scenario_file(tmp_path, text, extra=", duration: 1.5, "
                               f"metrics_window_start: 0.5, {PACKAGE_GAINS}")
    out = tmp_path / "out"
    assert main(["simulate", "--scenario_file", scenarios, "--scenario_name", "s",
                 "--out", str(out)]) == 0
    summary = capsys.readouterr().out
    assert "joint joint1 limits" in summary and "joint joint2 limits" in summary
    assert "[-0.1, 0.3] rad: first outside at" in summary
    report = json.loads((out / "metrics.json").read_text())["joint_limits"]
    log = np.load(out / "log.npz")
    t, r2 = log["t"], log["r"][:, 1]
    excess = np.maximum(np.maximum(-0.1 - r2, r2 - 0.3), 0.0)
    outside = np.flatnonzero(excess > 0)
    assert outside.size > 0
    assert report[0] == {"joint": "joint1", "lower_rad": None, "upper_rad": None,
                         "left_limits": False, "first_outside_s": None, "max_excess_rad": 0.0,
                         "samples_outside": 0}
    assert report[1]["joint"] == "joint2" and report[1]["left_limits"] is True
    assert (report[1]["lower_rad"], report[1]["upper_rad"]) == (-0.1, 0.3)
    assert report[1]["first_outside_s"] == t[outside[0]]
    assert report[1]["max_excess_rad"] == float(excess.max())
    assert report[1]["samples_outside"] == outside.size


def test_joint_limit_report_closed_form():
    from drake_aerial.model.model_file import JointLimit
    t = np.linspace(0.0, 1.0, 21)
    r = np.sin(2 * np.pi * t)[:, None]  # peaks at 1 at t = 0.25 (a sample)
    (row,) = joint_limit_report(t, r, [JointLimit("j", -2.0, 0.5)])
    # sin(2 pi t) > 0.5 for t in (1/12, 5/12): the 7 samples 0.1, 0.15, .., 0.4.
    assert row["first_outside_s"] == pytest.approx(0.1) and row["samples_outside"] == 7
    assert row["max_excess_rad"] == pytest.approx(0.5)


def test_build_diagram_from_python_with_a_model_file(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(URDF)
    scenario = Scenario(model_file=ModelFile(file=str(path), base_body="base",
                                             end_effector_frame="end_effector"))
    closed_loop = build_diagram(scenario)
    plant = closed_loop.plant
    assert plant.HasBodyNamed("link2") and plant.HasFrameNamed("end_effector")
    assert closed_loop.parameters == paper_parameters()
    # The run's plant is the file's: its visuals (the end effector's sphere among them).
    inspector = closed_loop.scene_graph.model_inspector()
    assert len(inspector.GetAllGeometryIds()) == 4


def test_model_file_path_is_relative_to_the_scenario_file(tmp_path):
    folder = tmp_path / "robots"
    folder.mkdir()
    (folder / "arm.urdf").write_text(URDF)
    scenarios = tmp_path / "scenarios.yaml"
    scenarios.write_text(f"s: {{model_file: {{file: robots/arm.urdf, {FIELDS}}}}}\n")
    scenario = load_scenario(filename=scenarios, scenario_name="s")
    assert scenario.model_file.file == str(folder / "arm.urdf")


def test_meshes_of_the_files_own_package(tmp_path):
    """package:// meshes resolve through the package.xml beside (or above) the file."""
    (tmp_path / "package.xml").write_text(
        '<?xml version="1.0"?><package format="2"><name>my_robot</name><version>0.0.1'
        '</version><description>d</description><maintainer email="a@b.c">m</maintainer>'
        '<license>BSD</license></package>')
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "tip.obj").write_text(
        "v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nv 0 0 0.01\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    (tmp_path / "urdf").mkdir()
    text = _replace('<sphere radius="0.015"/>',
                    '<mesh filename="package://my_robot/meshes/tip.obj"/>')
    (tmp_path / "urdf" / "arm.urdf").write_text(text)
    scenario = Scenario(model_file=ModelFile(file=str(tmp_path / "urdf" / "arm.urdf"),
                                             base_body="base", end_effector_frame="end_effector"))
    closed_loop = build_diagram(scenario)
    assert closed_loop.parameters == paper_parameters()


def test_plan_optimize_and_compare_on_a_model_file(tmp_path):
    waypoints = ("{trajectory: !WaypointTrajectory {times: [0.0, 3.0], positions: "
                 "[[1.3, 0.0, -0.1], [1.8, 0.5, 0.4]], rpy: [[0.0, 0.0, 0.0], "
                 "[0.3, 0.2, 0.8]]}, duration: 3.0}")
    assert main(["plan", "--optimize", "--scenario_name", "paper_urdf", "--scenario_text",
                 waypoints, "--out", str(tmp_path / "plan")]) == 0
    assert "model_file:" in (tmp_path / "plan" / "scenario.yaml").read_text()
    assert main(["compare", "--scenario_name", "paper_urdf", "--scenario_text",
                 "{duration: 0.3, metrics_window_start: 0.1}", "--out",
                 str(tmp_path / "compare")]) == 0


def test_a_sweep_sample_digests_the_model_file(tmp_path):
    from drake_aerial.experiments.sampling import inputs_digest
    scenarios = _scenario_file(tmp_path)
    before = inputs_digest(load_scenario(filename=scenarios, scenario_name="s"))
    (tmp_path / "arm.urdf").write_text(URDF.replace("paper_arm", "edited_arm"))
    assert inputs_digest(load_scenario(filename=scenarios, scenario_name="s")) != before


@pytest.mark.parametrize("text, expected", [
    ("{model_file: {file: arm.urdf, base: base}}", "the field 'base' is not one of ModelFile's"),
    ("{model_file: {file: '', base_body: base, end_effector_frame: end_effector}}",
     "model_file.file must be given"),
])
def test_bad_model_file_fields(tmp_path, capsys, monkeypatch, text, expected):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--scenario_text", text, "--out", "out"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], lines
    assert not (tmp_path / "out").exists()


def test_model_file_and_custom_model_are_exclusive():
    scenario = Scenario(model_file=ModelFile(file="package://drake_aerial/paper_arm.urdf",
                                             base_body="base", end_effector_frame="end_effector"),
                        custom_model=paper_parameters())
    with pytest.raises(ValueError, match="give model_file or custom_model, not both"):
        scenario.validate()


def test_simulate_on_the_shipped_sdformat_as_a_model_file_gives_three_joints_metrics(tmp_path):
    """The three-joint arm (SDFormat, an end-effector <frame>, non-parallel axes) read as
    a model file runs as the shipped model does."""
    model_file = ("{model_file: {file: 'package://drake_aerial/three_joint.sdf', base_body: "
                  "base, end_effector_frame: end_effector}, duration: 4.0}")
    metrics = {}
    for name, text in (("shipped", "{duration: 4.0}"), ("file", model_file)):
        assert main(["simulate", "--scenario_name", "three_joint", "--scenario_text", text,
                     "--out", str(tmp_path / name)]) == 0
        metrics[name] = _numbers(json.loads((tmp_path / name / "metrics.json").read_text()))
    assert metrics["file"] == metrics["shipped"]  # the same SDFormat text: bit for bit


def test_a_bad_sdformat_model_names_the_joint(tmp_path, capsys):
    text = sdf.to_sdf(paper_parameters()).replace(
        '<joint name="joint2" type="revolute">', '<joint name="joint2" type="prismatic">')
    scenarios = _scenario_file(tmp_path, text, name="arm.sdf",
                               fields="base_body: base, end_effector_frame: end_effector")
    assert main(["diagram", "--scenario_file", scenarios, "--scenario_name", "s", "--no_svg",
                 "--out", str(tmp_path / "out")]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "joint 'joint2'" in line and "is a prismatic joint" in line
    assert not (tmp_path / "out").exists()
