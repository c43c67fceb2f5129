"""Model files as hostile input, what their refusals say: a name read from the file is
printed escaped (no line break, carriage return or terminal control of its own) and cut
to validation.MAX_SHOWN_NAME, in an error and in a run's summary alike; every number the
file gives is held to the bounds a custom_model's are (finite, within
bounds.MAX_MAGNITUDE), so that no run goes on with numbers that overflow, and metrics
never say "diverged": false beside a peak that is not finite; a refusal names the actual
cause (a kinematic loop is called a loop, a ball joint gives one line)."""

import math

import pytest

from hostile_files import (
    JOINT2, SDF, URDF, URDF_LIMIT, refused, refused_urdf, replaced, scenario_file, sdf_including,
    simulate_argv, write)
from drake_aerial import bounds
from drake_aerial.cli import main
from drake_aerial.model import file_checks
from drake_aerial.simulation.outputs import finite_or_null, overflowed
from drake_aerial.validation import MAX_SHOWN_NAME

FORGED = "drake-aerial simulate: ok"
NO_FRAME = "base_body: base, end_effector_frame: nope"
PRISMATIC = JOINT2.replace("revolute", "prismatic")


# ----- names: escaped and cut -----------------------------------------------------------
@pytest.mark.parametrize("character", ["&#10;", "&#13;", "&#x85;", "&#x2028;"])
def test_a_name_with_a_line_break_stays_on_its_line(tmp_path, capfd, character):
    # Each breaks a line somewhere (str.splitlines: all four); XML keeps them in a value
    # written as a character reference.
    write(tmp_path, {"arm.urdf": URDF.replace('"link1"', f'"link1{character}{FORGED}"')})
    line = refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.urdf", fields=NO_FRAME),
                                        tmp_path / "out"), tmp_path, message="no such frame")
    assert FORGED in line and len(line.splitlines()) == 1


def test_a_long_name_is_cut(tmp_path, capfd):
    long_name = "L" * 1_000_000
    write(tmp_path, {"arm.urdf": replaced(JOINT2, PRISMATIC).replace('"joint2"',
                                                                     f'"{long_name}"')})
    line = refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.urdf"), tmp_path / "out"),
                   tmp_path, message="is a prismatic joint")
    assert "L" * (MAX_SHOWN_NAME // 2) in line and "L" * MAX_SHOWN_NAME not in line


def test_names_in_a_runs_summary_are_escaped_and_cut(tmp_path, capfd):
    # Joint 2 (its limits in the summary) and a camera joint off the arm (welded, in the
    # notes) hold a line break; the camera joint's name is long.
    camera = "cam&#10;" + FORGED + "C" * 500
    text = URDF.replace('"joint2"', f'"joint2&#10;{FORGED}"').replace("</robot>", (
        '<link name="cam"><inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" '
        'ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>'
        f'<joint name="{camera}" type="revolute"><parent link="base"/><child link="cam"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        "</robot>"))
    write(tmp_path, {"arm.urdf": text})
    scenarios = scenario_file(tmp_path, "arm.urdf", extra=", controller: {k_xi: 5.0}")
    assert main(simulate_argv(scenarios, tmp_path / "out")) == 0
    out = capfd.readouterr().out
    assert "welded 1 joint" in out and "joint2\\n" in out
    assert not any(line.lstrip().startswith(FORGED) for line in out.splitlines())
    assert "C" * MAX_SHOWN_NAME not in out


# ----- numbers: finite and within MAX_MAGNITUDE -----------------------------------------
LINK1_INERTIA = 'ixx="0.00001992" ixy="0" ixz="0" iyy="0.00022247" iyz="0" izz="0.0002224"'
JOINT2_ORIGIN = '<origin xyz="0.1634 0 0"/>\n    <axis'
#: (the model text, what the line says) for numbers beyond the bound or not finite.
NUMBERS = {
    "inertia_1e200": (replaced(LINK1_INERTIA, LINK1_INERTIA.replace("0.00001992", "1e200")),
                      "link 'link1': its inertia ixx 1e+200 is beyond the bound"),
    "mass_1e200": (replaced('<mass value="1.5"/>', '<mass value="1e200"/>'),
                   "link 'base': its mass value 1e+200 is beyond the bound"),
    "mass_nan": (replaced('<mass value="1.5"/>', '<mass value="nan"/>'),
                 "link 'base': its mass value nan is not finite"),
    "joint_offset_1e12": (replaced(JOINT2_ORIGIN, JOINT2_ORIGIN.replace("0.1634", "1e12")),
                          "joint 'joint2': its origin xyz 1e+12 is beyond the bound"),
    "damping_1e300": (replaced(URDF_LIMIT, URDF_LIMIT + '<dynamics damping="1e300"/>'),
                      "joint 'joint2': its dynamics damping 1e+300 is beyond the bound"),
    "box_1e300": (replaced('<box size="0.48 0.3 0.15"/>', '<box size="1e300 0.3 0.15"/>'),
                  "link 'base': its box size 1e+300"),
}


@pytest.mark.parametrize("case", sorted(NUMBERS))
def test_a_number_beyond_the_bound_is_refused_with_its_element(tmp_path, capfd, case):
    refused_urdf(tmp_path, capfd, *NUMBERS[case])


def test_sdformat_numbers_and_an_includes_are_held_too(tmp_path, capfd):
    inc = replaced("<mass>1.5</mass>", "<mass>1e200</mass>", SDF)
    write(tmp_path, {"inc.sdf": inc, "arm.sdf": sdf_including("inc.sdf")})
    refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.sdf"), tmp_path / "out"),
            tmp_path, message="inc.sdf:8: link 'base': its mass 1e+200 is beyond the bound")


def test_the_bound_itself_is_taken():
    # The check is |x| <= MAX_MAGNITUDE: the bound passes, the next float above it not.
    at = repr(float(bounds.MAX_MAGNITUDE))
    above = repr(math.nextafter(bounds.MAX_MAGNITUDE, math.inf))
    file_checks.check_text(replaced('<mass value="1.5"/>', f'<mass value="{at}"/>'),
                           "urdf", "arm.urdf")
    with pytest.raises(file_checks.BadInputError, match="is beyond the bound"):
        file_checks.check_text(replaced('<mass value="1.5"/>', f'<mass value="{above}"/>'),
                               "urdf", "arm.urdf")


def test_gains_scaled_past_the_bounds_name_the_robots_defaults(tmp_path, capfd):
    # A joint offset within the bound, but a model so far from the paper's that its own
    # gains (scaled to its inertias) are not.
    write(tmp_path, {"arm.urdf": replaced(JOINT2_ORIGIN, JOINT2_ORIGIN.replace("0.1634",
                                                                               "1e8"))})
    refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.urdf"), tmp_path / "out"),
            tmp_path, message="no gains given: the robot's own defaults")


def test_a_metric_that_is_not_finite_is_a_diverged_run():
    unavailable = {}
    values = finite_or_null({"peak_command": {"F0_z1_N": math.inf}, "rms": 0.1},
                            unavailable)
    assert values["peak_command"]["F0_z1_N"] is None
    assert overflowed(unavailable) == ["peak_command"]
    assert overflowed({"ee_position_error_rms_m": "the metrics window is empty"}) == []


# ----- refusals that name the cause -----------------------------------------------------
CLOSER = ('<joint name="closer" type="revolute"><parent>link2</parent><child>{child}</child>'
          '<axis><xyz>0 0 1</xyz></axis></joint></model>')
LOOPS = {
    "urdf_two_joints_move_a_link": (
        "arm.urdf", URDF.replace("</robot>", (
            '<joint name="closer" type="revolute"><parent link="link2"/><child link="link1"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>'
            "</joint></robot>")), "link 'link1' is the child of two joints"),
    "sdf_chain_back_to_the_base": ("arm.sdf", SDF.replace("</model>", CLOSER.format(
        child="base")), "the joints 'joint1', 'closer', 'joint2' lead from link"),
}


@pytest.mark.parametrize("case", sorted(LOOPS))
def test_a_kinematic_loop_is_called_a_loop(tmp_path, capfd, case):
    name, text, message = LOOPS[case]
    write(tmp_path, {name: text})
    line = refused(capfd, simulate_argv(scenario_file(tmp_path, name), tmp_path / "out"),
                   tmp_path, message=message)
    assert "kinematic loop" in line and "off the chain" not in line


def test_a_loop_in_an_include_is_called_a_loop(tmp_path, capfd):
    write(tmp_path, {"inc.sdf": SDF.replace("</model>", CLOSER.format(child="link1")),
                     "arm.sdf": sdf_including("inc.sdf")})
    refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.sdf"), tmp_path / "out"),
            tmp_path, message="a kinematic loop: link 'link1' is the child of two joints")


BALL_URDF = ('<drake:joint name="joint2" type="ball"><parent link="link1"/><child '
             'link="link2"/><origin xyz="0.1634 0 0"/></drake:joint>')


@pytest.mark.parametrize("name, text", [
    ("arm.urdf", URDF[:URDF.index(JOINT2)] + BALL_URDF
     + URDF[URDF.index("</joint>", URDF.index(JOINT2)) + len("</joint>"):]),
    ("arm.sdf", replaced(JOINT2, JOINT2.replace("revolute", "ball"), SDF)),
])
def test_a_ball_joint_is_one_line(tmp_path, capfd, name, text):
    write(tmp_path, {name: text})
    refused(capfd, simulate_argv(scenario_file(tmp_path, name), tmp_path / "out"), tmp_path,
            message="joint 'joint2' on the chain from 'base' to frame 'end_effector' is a "
                    "ball_rpy joint")


def test_an_sdformat_version_that_is_no_number_is_named(tmp_path, capfd):
    write(tmp_path, {"arm.sdf": replaced('<sdf version="1.9">', '<sdf version="abc">', SDF)})
    refused(capfd, simulate_argv(scenario_file(tmp_path, "arm.sdf"), tmp_path / "out"),
            tmp_path, message="arm.sdf:3: the <sdf> element's version is not a version number")
