"""Every count an input sets has one bound in drake_aerial.bounds, refused before any work
(the YAML reader's schema pass, or the model file's XML pass, before Drake's loader or
parser builds an entry of it): walls, pipes, the arm's joints, waypoints, rotors, a
sweep's gains and grids, package folders; a model file's bodies, joints, geometries,
nesting, size and includes. At the bound it is taken, one past it refused in one line
naming the bound, within hostile_files.TIME_LIMIT_S. And every list field of the
schema is either bounded so or of a length the model fixes (the test that fails when a
new list field comes without a bound)."""

import dataclasses
import types
import typing

import pytest

from hostile_files import (
    SDF, URDF, refused, refused_urdf, scenario_file, sdf_including, simulate_argv, write)
from drake_aerial import bounds
from drake_aerial.experiments.sampling import Sweep
from drake_aerial.model.environment import EnvironmentConfig, PipeConfig, WallConfig
from drake_aerial.scenario import Scenario, load_scenario
from drake_aerial.validation import BadInputError, count_bound


def _text_refused(capfd, tmp_path, text, message, command="simulate"):
    extra = ["--samples", "2"] if command == "sweep" else []
    refused(capfd, [command, *extra, "--scenario_text", text, "--out", str(tmp_path / "out")],
            tmp_path, message=message)


def _links(count: int) -> str:
    link = "{mass: 0.1, inertia: [2e-5, 2.2e-4, 2.2e-4], length: 0.1, joint_axis: [0, -1, 0]}"
    return ", ".join([link] * count)


# ----- a scenario's lists ---------------------------------------------------------------
@pytest.mark.parametrize("count", [bounds.MAX_WALLS + 1, 20_000])
def test_walls_beyond_the_bound_are_refused_before_any_is_read(tmp_path, capfd, count):
    # (named with the text's line: the YAML reader's pass, before Drake's loader)
    _text_refused(capfd, tmp_path, "{environment: {walls: [" + "{}, " * count + "]}}",
                  f"scenario_text:1: environment.walls has {count} entries, more than "
                  f"{bounds.MAX_WALLS} (drake_aerial.bounds.MAX_WALLS)")


def test_pipes_beyond_the_bound_are_refused(tmp_path, capfd):
    _text_refused(capfd, tmp_path, "{environment: {pipes: [" + "{}, " * (bounds.MAX_PIPES + 1)
                  + "]}}", "(drake_aerial.bounds.MAX_PIPES)")


def test_walls_and_pipes_at_the_bound_are_taken():
    walls = ", ".join(f"{{position: [{3 + i}, 0, 0]}}" for i in range(bounds.MAX_WALLS))
    pipes = ", ".join(f"{{position: [{-3 - i}, 0, 0]}}" for i in range(bounds.MAX_PIPES))
    scenario = load_scenario(scenario_text=f"{{environment: {{walls: [{walls}], "
                                           f"pipes: [{pipes}]}}}}")
    assert len(scenario.environment.walls) == bounds.MAX_WALLS


def test_a_scenario_built_in_python_is_held_to_the_same_bounds():
    scenario = Scenario(environment=EnvironmentConfig(
        walls=[WallConfig() for _ in range(bounds.MAX_WALLS + 1)]))
    with pytest.raises(BadInputError, match="environment.walls has .* more than "
                                            f"{bounds.MAX_WALLS}"):
        scenario.validate()
    scenario = Scenario(environment=EnvironmentConfig(
        pipes=[PipeConfig() for _ in range(bounds.MAX_PIPES + 1)]))
    with pytest.raises(BadInputError, match="MAX_PIPES"):
        scenario.validate()


@pytest.mark.parametrize("count", [bounds.MAX_JOINTS + 1, 300])
def test_a_custom_chain_beyond_the_bound_is_refused(tmp_path, capfd, count):
    _text_refused(capfd, tmp_path, f"{{custom_model: {{links: [{_links(count)}]}}}}",
                  f"custom_model.links has {count} entries, more than {bounds.MAX_JOINTS}")


def test_a_custom_chain_at_the_bound_is_taken():
    n = bounds.MAX_JOINTS
    scenario = load_scenario(scenario_text=f"{{initial_joints: [{', '.join(['0.1'] * n)}], "
                                           "controller: {k_r: [2.0], k_rdot: [0.1], "
                                           "ki_r: [2.0]}, "
                                           f"custom_model: {{links: [{_links(n)}]}}}}")
    assert len(scenario.custom_model.links) == n


@pytest.mark.parametrize("text, bound", [
    ("{trajectory: !WaypointTrajectory {times: [%s]}}", "MAX_WAYPOINTS"),
    ("{joint_references: [!JointKnots {times: [%s]}]}", "MAX_WAYPOINTS"),
    ("{platform: {rotors: [%s]}}", "MAX_ROTORS"),
])
def test_waypoints_knots_and_rotors_beyond_their_bounds(tmp_path, capfd, text, bound):
    count = getattr(bounds, bound) + 1
    entries = "{}, " * count if "rotors" in text else ", ".join(map(str, range(count)))
    _text_refused(capfd, tmp_path, text % entries,
                  f"has {count} entries, more than {count - 1} (drake_aerial.bounds.{bound})")


@pytest.mark.parametrize("sweep, bound", [
    ("{gains: [%s]}" % ", ".join(["{name: kp, low: 1, high: 2}"]
                                 * (bounds.MAX_SWEEP_GAINS + 1)), "MAX_SWEEP_GAINS"),
    ("{gains: [{name: kp, values: [%s]}]}" % ", ".join(["1"] * (bounds.MAX_SWEEP_SAMPLES + 1)),
     "MAX_SWEEP_SAMPLES"),
    ("{sensors: [%s]}" % ", ".join(["{name: imu.rate_hz, values: [500.0]}"]
                                   * (bounds.MAX_SWEEP_SENSOR_FACTORS + 1)),
     "MAX_SWEEP_SENSOR_FACTORS"),
    ("{sensors: [{name: imu.rate_hz, values: [%s]}]}"
     % ", ".join(["1"] * (bounds.MAX_SWEEP_SAMPLES + 1)), "MAX_SWEEP_SAMPLES"),
])
def test_a_sweeps_gains_and_grid_beyond_their_bounds(tmp_path, capfd, sweep, bound):
    refused(capfd, ["sweep", "--samples", "2", "--sweep_text", sweep, "--out",
                    str(tmp_path / "out")], tmp_path, message=f"drake_aerial.bounds.{bound}")


def test_a_grid_of_many_points_is_never_built():
    # 10 gains of 20 values: 1e13 grid points; a sample takes its own in microseconds.
    from drake_aerial.experiments.sampling import GainSampling, _grid_point
    names = ["kp", "kv", "ki", "k_xi", "k_omega", "k_r", "k_rdot", "ki_r", "delta", "kp"]
    sweep = Sweep(gains=[GainSampling(name=name, values=list(range(20))) for name in names])
    point, sensors = _grid_point(sweep, 20**10 - 1)  # the last: every gain's last value
    assert point == {name: 19 for name in names} and sensors == []


# ----- a model file's counts ------------------------------------------------------------
def _chain(n: int) -> str:
    """A URDF of the paper's base and a chain of n revolute joints."""
    parts = [URDF[:URDF.index('<link name="link1">')]]
    for i in range(1, n + 1):
        parent = "base" if i == 1 else f"l{i - 1}"
        parts.append(f'<link name="l{i}"><inertial><origin xyz="0.05 0 0"/><mass value="0.1"/>'
                     '<inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/>'
                     f'</inertial></link><joint name="j{i}" type="revolute"><parent link='
                     f'"{parent}"/><child link="l{i}"/><origin xyz="{0 if i == 1 else 0.1} 0 '
                     '0"/><axis xyz="0 -1 0"/></joint>\n')
    parts.append(f'<link name="end_effector"/><joint name="weld" type="fixed"><parent link='
                 f'"l{n}"/><child link="end_effector"/></joint></robot>\n')
    return "".join(parts)


def _bare(tag: str, count: int) -> str:
    if tag == "link":
        return "".join(f'<link name="extra{i}"/>' for i in range(count))
    return "".join('<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>'
                   for _ in range(count))


#: (the model text, what the line says).
MODEL_COUNTS = {
    "chain_beyond_max_joints": (_chain(bounds.MAX_JOINTS + 1),
                                f"{bounds.MAX_JOINTS + 1} revolute joints between the base "
                                f"'base' and frame 'end_effector', more than "
                                f"{bounds.MAX_JOINTS} (drake_aerial.bounds.MAX_JOINTS)"),
    "chain_of_300": (_chain(300), "(drake_aerial.bounds.MAX_MODEL_"),
    "bodies": (URDF.replace("</robot>", _bare("link", bounds.MAX_MODEL_BODIES) + "</robot>"),
               "(drake_aerial.bounds.MAX_MODEL_BODIES)"),
    "geometries": (URDF.replace("</visual>", "</visual>" + _bare(
        "visual", bounds.MAX_MODEL_GEOMETRIES), 1),
        "(drake_aerial.bounds.MAX_MODEL_GEOMETRIES)"),
    "nesting": (URDF.replace("</robot>", "<a>" * bounds.MAX_MODEL_XML_DEPTH
                             + "</a>" * bounds.MAX_MODEL_XML_DEPTH + "</robot>"),
                f"elements nested deeper than {bounds.MAX_MODEL_XML_DEPTH} levels"),
    "size": (URDF + "<!--" + " " * bounds.MAX_MODEL_FILE_BYTES + "-->",
             f"larger than {bounds.MAX_MODEL_FILE_BYTES} bytes"),
}


@pytest.mark.parametrize("case", sorted(MODEL_COUNTS))
def test_a_model_files_counts_beyond_their_bounds(tmp_path, capfd, case):
    refused_urdf(tmp_path, capfd, *MODEL_COUNTS[case])


def test_a_chain_at_the_bound_is_taken():
    from drake_aerial.model.model_file import ModelFile, load_model_file
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "arm.urdf"
        path.write_text(_chain(bounds.MAX_JOINTS))
        loaded = load_model_file(ModelFile(file=str(path), base_body="base",
                                           end_effector_frame="end_effector"))
        assert loaded.parameters.n == bounds.MAX_JOINTS


def test_includes_are_counted_with_the_model(tmp_path, capfd):
    links = "".join(f"<link name='b{i}'/>" for i in range(bounds.MAX_MODEL_BODIES // 2 + 1))
    inc = f"<sdf version='1.9'><model name='x'>{links}</model></sdf>"
    includes = "".join(f"<include><uri>file://{tmp_path}/inc.sdf</uri><name>i{k}</name>"
                       "</include>" for k in range(2))
    write(tmp_path, {"inc.sdf": inc, "arm.sdf": f"<sdf version='1.9'><model name='m'>"
                                                 f"{includes}</model></sdf>"})
    refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.sdf"), tmp_path / "out"),
            tmp_path, message="with its includes: ")


def test_files_included_beyond_the_bound(tmp_path, capfd):
    inc = "<sdf version='1.9'><model name='x'><link name='b'/></model></sdf>"
    includes = "".join(f"<include><uri>file://{tmp_path}/inc.sdf</uri><name>i{k}</name>"
                       "</include>" for k in range(bounds.MAX_MODEL_INCLUDES + 1))
    write(tmp_path, {"inc.sdf": inc, "arm.sdf": f"<sdf version='1.9'><model name='m'>"
                                                 f"{includes}</model></sdf>"})
    refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.sdf"), tmp_path / "out"),
            tmp_path, message=f"more than {bounds.MAX_MODEL_INCLUDES} files included")


def test_an_include_of_itself_ends_at_the_bound(tmp_path, capfd):
    write(tmp_path, {"arm.sdf": sdf_including("arm.sdf")})
    refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.sdf"), tmp_path / "out"),
            tmp_path, message="(drake_aerial.bounds.MAX_MODEL_INCLUDES)")


@pytest.mark.parametrize("folders, refused_", [(3, False), (4, True)])
def test_package_folders_looked_through_are_bounded(tmp_path, capfd, monkeypatch, folders,
                                                    refused_):
    # (the bound lowered: the walk counts the folder given and each folder below it)
    monkeypatch.setattr(bounds, "MAX_PACKAGE_FOLDERS", 4)
    for i in range(folders):
        (tmp_path / "pp" / f"f{i}").mkdir(parents=True)
    write(tmp_path, {"arm.urdf": URDF})
    scenarios = scenario_file(tmp_path, "arm.urdf",
                              fields="base_body: base, end_effector_frame: end_effector, "
                                     "package_paths: [pp]")
    if refused_:
        refused(capfd, simulate_argv(scenarios, tmp_path / "out"), tmp_path,
                message="pp holds more than 4 folders")
    else:
        assert load_scenario(filename=scenarios, scenario_name="s").model_file is not None


def test_a_whole_file_system_as_a_package_folder(tmp_path, capfd):
    write(tmp_path, {"arm.urdf": URDF})
    scenarios = scenario_file(tmp_path, "arm.urdf", fields=(
        "base_body: base, end_effector_frame: end_effector, package_paths: [/]"))
    refused(capfd, simulate_argv(scenarios, tmp_path / "out"), tmp_path,
            message="(drake_aerial.bounds.MAX_PACKAGE_FOLDERS)")


# ----- every list field is bounded, or its length is the model's ------------------------
#: List fields whose length is fixed (a 3-vector, rpy, a quaternion's 4) or set by the
#: model (n, n - 1, 6 + n, 4 (n + 1)), each checked against it after the YAML's node
#: bound (bounds.MAX_YAML_NODES) held it; a dict of xacro arguments is held by that too.
FIXED_OR_PER_MODEL = {
    "BaseParameters.inertia", "BaseParameters.inertia_products", "BaseParameters.com",
    "LinkParameters.inertia", "LinkParameters.joint_axis", "LinkParameters.joint_offset",
    "LinkParameters.com", "LinkParameters.inertia_products",
    "AerialManipulatorParameters.z1_perp", "AerialManipulatorParameters.end_effector_rpy",
    "ModelFile.z1_perp", "ModelFile.xacro_args", "ScrewTrajectory.offset",
    "ScrewTrajectory.attitude_axis", "Scenario.initial_base_position",
    "Scenario.initial_base_rpy", "Scenario.initial_base_angular_velocity",
    "ControllerConfig.kp", "ControllerConfig.kv", "ControllerConfig.ki", "ControllerConfig.k_r",
    "ControllerConfig.k_rdot", "ControllerConfig.ki_r", "RotorConfig.position",
    "RotorConfig.direction", "PlatformConfig.rotor_axis", "DisturbanceConfig.amplitude",
    "ForceTaskConfig.normal", "ForceTaskConfig.start_position",
    "ForceTaskConfig.contact_position", "ForceTaskConfig.slide", "ForceTaskConfig.rpy",
    "WallConfig.position", "WallConfig.rpy", "WallConfig.size", "PipeConfig.position",
    "PipeConfig.rpy", "ToolConfig.offset", "UncertaintyConfig.factors",
    "PlanLimits.max_joint_torque", "ImuConfig.gyro_constant_bias",
    "ImuConfig.accel_constant_bias",
}


def _list_fields(cls, found: dict, seen: set) -> None:
    """{"Class.field": the class} of every list or dict field of the dataclass tree."""
    if cls in seen or not dataclasses.is_dataclass(cls):
        return
    seen.add(cls)
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        pending = [(hints[f.name], True)]  # (a type, whether it is the field's own)
        while pending:
            hint, own = pending.pop()
            origin = typing.get_origin(hint)
            if origin in (list, dict) and own:
                found[f"{cls.__name__}.{f.name}"] = cls
            if origin in (typing.Union, types.UnionType):
                pending.extend((arg, own) for arg in typing.get_args(hint))
            elif origin in (list, dict):
                pending.extend((arg, False) for arg in typing.get_args(hint))
            else:
                _list_fields(hint, found, seen)


def test_every_list_field_has_a_bound_or_the_models_length():
    found = {}
    for root in (Scenario, Sweep):
        _list_fields(root, found, set())
    def fixed(key, cls):
        name = key.split(".")[1]
        return any(f"{c.__name__}.{name}" in FIXED_OR_PER_MODEL for c in cls.__mro__)

    unbounded = {key for key, cls in found.items()
                 if count_bound(cls, key.split(".")[1]) is None and not fixed(key, cls)}
    assert not unbounded, f"list fields without a bound (drake_aerial.bounds.LIST_BOUNDS): " \
                          f"{sorted(unbounded)}"
    assert FIXED_OR_PER_MODEL <= set(found), sorted(FIXED_OR_PER_MODEL - set(found))
    for key in bounds.LIST_BOUNDS:  # each names a field there is (of a class or its base)
        owner, name = key.split(".")
        assert any(k.split(".")[1] == name and owner in [c.__name__ for c in cls.__mro__]
                   for k, cls in found.items()), key
