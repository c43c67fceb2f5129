"""The flat-platform report (model.rotors.flat_platform_report): a platform whose thrust
directions are all parallel has no sideways force in span(z1, z1_perp); the report says
so, with the rank of the allocation map (against numpy's matrix_rank), and its tilt
fixes it (the tilted platform passes the checks, its lateral-to-normal ratio the closed
form tan); `plan` on a flat-rotor model file names what its trajectory asks of the
platform (the largest force along z1, when, the tilt that makes it) against the plan on
the ideal wrench, and the shipped tilt short of that tilt leaves the envelope there."""

import math

import numpy as np
import pytest

from drake_aerial.model.parameters import paper_parameters
from drake_aerial.model.rotors import (
    PlatformConfig, RotorConfig, allocation_matrix, flat_platform_report, tilted_alternately,
    tilted_rotors)
from drake_aerial.scenario import load_scenario
from drake_aerial.validation import BadInputError
from helpers import random_rotation

P = paper_parameters()
Z1, Z1_PERP = np.asarray(P.z1), np.asarray(P.z1_perp)


def flat(count: int) -> PlatformConfig:
    return tilted_rotors(count, radius=0.3, tilt=0.0, thrust_max=10.0)


def turned(platform: PlatformConfig, R) -> PlatformConfig:
    """The platform in a base frame turned by R (positions and directions)."""
    return PlatformConfig(rotors=[
        RotorConfig(position=(R @ r.position).tolist(), direction=(R @ r.direction).tolist(),
                    spin=r.spin, thrust_max=r.thrust_max) for r in platform.rotors])


def test_a_flat_hexarotor_is_rank_4_and_the_suggested_tilt_makes_it_rank_5():
    platform = flat(6)
    assert np.linalg.matrix_rank(allocation_matrix(platform, Z1, Z1_PERP)) == 4
    report = flat_platform_report(platform, Z1, Z1_PERP)
    assert report.startswith("platform.rotors: all 6 thrust directions are parallel")
    assert "has rank 4 < 5, no base force along z1 (sideways)" in report
    tilt = math.atan(0.1)
    assert f"+-{math.degrees(tilt):.2f} deg" in report and report.endswith("gives rank 5")
    assert "\n" not in report
    fixed = tilted_alternately(platform, Z1, Z1_PERP, tilt)
    assert np.linalg.matrix_rank(allocation_matrix(fixed, Z1, Z1_PERP)) == 5
    fixed.validate(Z1, Z1_PERP)  # unit directions, in span(z1, z1_perp)
    d = fixed.directions()
    np.testing.assert_allclose(np.abs(d @ Z1) / (d @ Z1_PERP), 0.1, rtol=1e-12)
    assert flat_platform_report(fixed, Z1, Z1_PERP) is None


def test_the_report_holds_in_any_base_frame():
    rng = np.random.default_rng(4)
    R = random_rotation(rng)
    platform = turned(flat(6), R)
    report = flat_platform_report(platform, R @ Z1, R @ Z1_PERP, lateral_ratio=0.25)
    assert "has rank 4 < 5, no base force along z1 (sideways)" in report
    assert f"+-{math.degrees(math.atan(0.25)):.2f} deg" in report
    fixed = tilted_alternately(platform, R @ Z1, R @ Z1_PERP, math.atan(0.25))
    assert np.linalg.matrix_rank(allocation_matrix(fixed, R @ Z1, R @ Z1_PERP)) == 5
    fixed.validate(R @ Z1, R @ Z1_PERP)


def test_a_flat_quadrotor_needs_more_rotors_and_coincident_rotors_need_moving():
    report = flat_platform_report(flat(4), Z1, Z1_PERP)
    assert "has rank 4 < 5" in report
    assert report.endswith("gives only rank 4: a tilted platform needs at least 5 rotors")
    stacked = PlatformConfig(rotors=[RotorConfig(position=[0.25, 0.0, 0.0])] * 6)
    rank = np.linalg.matrix_rank(allocation_matrix(stacked, Z1, Z1_PERP))
    report = flat_platform_report(stacked, Z1, Z1_PERP)
    assert f"has rank {rank} < 5" in report
    assert report.endswith("move the rotors apart as well")


def test_antiparallel_rotors_are_flat_too():
    platform = flat(6)
    platform.rotors[2].direction = [0.0, 0.0, -1.0]
    assert "has rank 4 < 5" in flat_platform_report(platform, Z1, Z1_PERP)


def test_a_good_platform_has_no_report():
    shipped = load_scenario(scenario_name="paper_rotors").platform
    assert flat_platform_report(shipped, Z1, Z1_PERP) is None
    # A rank-deficient platform that is not flat is not this report's.
    bunched = tilted_rotors(6, radius=0.0, tilt=0.3, thrust_max=10.0)
    rank = np.linalg.matrix_rank(allocation_matrix(bunched, Z1, Z1_PERP))
    assert rank < 5 and flat_platform_report(bunched, Z1, Z1_PERP) is None
    with pytest.raises(BadInputError, match=rf"has rank {rank} < 5: .*\(move or tilt"):
        bunched.validate(Z1, Z1_PERP)


def test_validate_refuses_a_flat_platform_with_the_report():
    with pytest.raises(BadInputError) as error:
        flat(6).validate(Z1, Z1_PERP)
    assert str(error.value) == flat_platform_report(flat(6), Z1, Z1_PERP)


@pytest.mark.parametrize("ratio", [0.0, -0.1, math.inf, math.nan])
def test_a_bad_lateral_ratio_is_a_one_line_error(ratio):
    with pytest.raises(BadInputError, match="lateral_ratio=.* must be positive and finite"):
        flat_platform_report(flat(6), Z1, Z1_PERP, lateral_ratio=ratio)


XACRO = "package://drake_aerial/hexarotor_arm/urdf/hexarotor_arm.urdf.xacro"


def _hexarotor(tilt_deg: str, extra: str = "") -> str:
    """hexarotor_arm with its rotors tilted by ``tilt_deg`` (its xacro argument)."""
    return (f"{{model: !ModelFile {{file: {XACRO}, base_body: base_link, end_effector_frame: "
            f"tool0, xacro_args: {{rotor_tilt_deg: '{tilt_deg}'}}}}, duration: 10.0{extra}}}")


def test_plan_names_what_the_trajectory_asks_of_a_flat_rotor_file(tmp_path, capsys):
    """The shipped xacro with its rotors flat (the rotor links read as the platform):
    `plan` exits 2 with one line, writes nothing, and the line's numbers are the plan's
    on the ideal wrench (the same scenario without a platform): the largest |F0_z1|, its
    time, and the tilt atan(max |F0_z1| / F0_z1perp), with the rank it gives."""
    import re
    from drake_aerial.cli import main
    from drake_aerial.experiments.plan_outputs import scenario_plan
    out = tmp_path / "plan"
    assert main(["plan", "--scenario_name", "hexarotor_arm", "--scenario_text",
                 _hexarotor("0"), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    (printed,) = captured.err.strip().splitlines()
    assert "Traceback" not in captured.err and not out.exists()
    assert "a force along z1 a flat platform cannot make" in printed
    # simulate (and any other reader of the scenario) refuses it with the report alone.
    with pytest.raises(BadInputError) as refused:
        load_scenario(scenario_name="hexarotor_arm", scenario_text=_hexarotor("0"))
    assert str(refused.value).startswith("platform.rotors: all 6 thrust directions are "
                                         "parallel")
    assert "; platform.rotors: all 6 thrust directions are parallel" in printed
    ideal = scenario_plan(load_scenario(scenario_name="hexarotor_arm", scenario_text=(
        _hexarotor("0", ", platform: null"))))
    F0_z1, t = ideal.column("F0_z1"), ideal.column("t")
    peak = int(np.argmax(np.abs(F0_z1)))
    numbers = re.search(r"F0_z1 = (\S+) N at t = (\S+) s", printed)
    assert float(numbers.group(1)) == F0_z1[peak] and float(numbers.group(2)) == t[peak]
    assert abs(F0_z1[peak]) > 10.0   # newtons sideways: the whole weight's order
    ratio = np.max(np.abs(F0_z1) / ideal.column("F0_z1perp"))
    tilt = math.degrees(math.atan(ratio))
    assert f"a tilt of at least {tilt:.2f} deg" in printed and printed.endswith("gives rank 5")
    # The xacro's default 55 deg rotors are short of it (tan 55 deg < the ratio): at the
    # steepest sample no thrusts within any bounds make the force, the plan is outside
    # there; the shipped scenario's 65 deg make it.
    assert math.tan(math.radians(55.0)) < ratio < math.tan(math.radians(65.0))
    steepest = int(np.argmax(np.abs(F0_z1) / ideal.column("F0_z1perp")))
    for tilt, outside in (("55", True), ("65", False)):
        plan = scenario_plan(load_scenario(scenario_name="hexarotor_arm", scenario_text=(
            _hexarotor(tilt))))
        assert (plan.column("rotor_outside")[steepest] == 1.0) == outside, tilt
        assert (plan.column("margin_rotor")[steepest] < 0.0) == outside, tilt
