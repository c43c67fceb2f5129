"""Drake's own assertions (a failed DRAKE_DEMAND, which pydrake raises as SystemExit):
the inputs that trigger them are refused before Drake sees them (exit 2, one line naming
the joint and the line); one that still comes is caught at every entry point: the
Python API's validation (a BadInputError), the command line (exit 1, an internal error in
one line, its traceback saved), and a sweep's samples (recorded as that sample's
failure, in this process or in a worker, and the sweep goes on; ``--resume`` runs them
again). A real assertion of Drake's is triggered (``drake_assertion``): nothing stands in
for it."""

import json
import os
import subprocess
import sys
import time

import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia

from hostile_files import (
    SDF, SDF_LIMIT, URDF, URDF_LIMIT, TIME_LIMIT_S, refused, replaced, scenario_file,
    sdf_including, simulate_argv, write)
from drake_aerial.cli import main
from drake_aerial.experiments import sweep
from drake_aerial.scenario import load_scenario
from drake_aerial.validation import BadInputError, drake_failure


def drake_assertion():
    """A joint whose lower limit is above its upper: Drake's Joint() demands otherwise."""
    plant = MultibodyPlant(0.0)
    body = plant.AddRigidBody("body", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    RevoluteJoint("joint", plant.world_frame(), body.body_frame(), [0.0, 0.0, 1.0],
                  pos_lower_limit=1.0, pos_upper_limit=-1.0)


def test_drake_raises_its_assertion_as_system_exit():
    # What every catch below stands on (a pydrake that raised something else would make
    # them moot: this test says so).
    with pytest.raises(SystemExit) as info:
        drake_assertion()
    assert drake_failure(info.value).startswith("Failure at ")


# ----- the inputs that trigger one: refused before Drake sees them ----------------------
ASSERTED = {
    "urdf_inverted_limit": ("arm.urdf", {"arm.urdf": replaced(URDF_LIMIT, URDF_LIMIT.replace(
        'lower="-1.5" upper="1.5"', 'lower="1.5" upper="-1.5"'))},
        "arm.urdf:63: joint 'joint2': its lower limit 1.5 is above its upper limit -1.5"),
    "urdf_negative_velocity": ("arm.urdf", {"arm.urdf": replaced(URDF_LIMIT, URDF_LIMIT.replace(
        'velocity="10"', 'velocity="-10"'))},
        "arm.urdf:63: joint 'joint2': its velocity limit -10 is negative"),
    "urdf_nan_limit": ("arm.urdf", {"arm.urdf": replaced(URDF_LIMIT, URDF_LIMIT.replace(
        'lower="-1.5"', 'lower="nan"'))}, "joint 'joint2': its lower limit is NaN"),
    "sdf_inverted_limit": ("arm.sdf", {"arm.sdf": SDF.replace(
        SDF_LIMIT, "<limit><lower>1</lower><upper>-1</upper><effort>1e6</effort></limit>", 1)},
        "arm.sdf:41: joint 'joint1': its lower limit 1 is above its upper limit -1"),
    "sdf_negative_velocity": ("arm.sdf", {"arm.sdf": SDF.replace(
        SDF_LIMIT, "<limit><velocity>-5</velocity><effort>1e6</effort></limit>", 1)},
        "joint 'joint1': its velocity limit -5 is negative"),
    "include_inverted_limit": ("arm.sdf", {"inc.sdf": SDF.replace(
        SDF_LIMIT, "<limit><lower>1</lower><upper>-1</upper><effort>1e6</effort></limit>", 1),
        "arm.sdf": sdf_including("inc.sdf")},
        "inc.sdf:41: joint 'joint1': its lower limit 1 is above its upper limit -1"),
}


@pytest.mark.parametrize("case", sorted(ASSERTED))
def test_an_input_drake_asserts_on_is_refused_naming_the_joint(tmp_path, capfd, case):
    model, files, message = ASSERTED[case]
    write(tmp_path, files)
    refused(capfd, simulate_argv(scenario_file(tmp_path, model), tmp_path / "out"), tmp_path,
            message=message)


def test_the_python_apis_validation_raises_bad_input_not_system_exit(tmp_path):
    model, files, message = ASSERTED["urdf_inverted_limit"]
    write(tmp_path, files)
    with pytest.raises(BadInputError, match="its lower limit 1.5 is above"):
        load_scenario(filename=scenario_file(tmp_path, model), scenario_name="s")


def test_an_assertion_in_validation_is_bad_input(monkeypatch, tmp_path, capfd):
    # Validation only reads the input: what fails there, the input caused.
    from drake_aerial import scenario as scenario_module

    def asserting(spec):
        drake_assertion()

    monkeypatch.setattr(scenario_module, "resolve_model", asserting)
    with pytest.raises(BadInputError) as info:
        load_scenario(scenario_text="{duration: 0.05}")
    assert str(info.value).startswith("Drake refused the scenario: Joint(): condition ")
    assert "bazel-out" not in str(info.value) and "Failure at" not in str(info.value)
    refused(capfd, ["simulate", "--scenario_text", "{duration: 0.05}", "--out",
                    str(tmp_path / "out")], tmp_path, message="Drake refused the scenario")


def test_an_assertion_mid_run_is_an_internal_error_in_one_line(monkeypatch, tmp_path, capfd):
    from drake_aerial.control import shape_kernel

    def asserting_tick(*args):
        drake_assertion()

    monkeypatch.setattr(shape_kernel, "shape_tick_on_model", asserting_tick)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    (tmp_path / "work").mkdir()
    line = refused(capfd, ["simulate", "--scenario_text", "{duration: 0.05}", "--out",
                           str(tmp_path / "work" / "out")], tmp_path / "work", status=1,
                   message="internal error (a bug of drake-aerial, not of the input): "
                           "Drake's internal condition failed: Joint(): condition ")
    assert "bazel-out" not in line
    (traceback,) = (tmp_path / "cache" / "drake-aerial").iterdir()
    # (Drake's C++ rethrew it: its whole message, source path and all, is kept there)
    assert str(traceback) in line and "Failure at " in traceback.read_text()


# ----- a sweep: the sample fails, the sweep goes on, --resume runs it again -------------
SEEDS = "0,1,2,3"
ASSERTING_SEEDS = (1, 3)
SHORT = "{duration: 0.05, metrics_window_start: 0.0}"


def _sweep_args(out, *flags):
    return ["sweep", "--seeds", SEEDS, "--scenario_text", SHORT, "--out", str(out), *flags]


def _records(out) -> dict:
    lines = (out / "records.jsonl").read_text().splitlines()
    return {json.loads(line)["parameters"]["random_seed"]: json.loads(line) for line in lines}


def _check_failed_and_went_on(out) -> dict:
    records = _records(out)
    assert sorted(records) == [0, 1, 2, 3]
    for seed, record in records.items():
        if seed in ASSERTING_SEEDS:
            assert record["status"] == "failed", record
            assert record["error"].startswith("Drake's internal condition failed: Joint(): ")
            assert "bazel-out" not in record["error"]
        else:
            assert record["status"] == "ok", record
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["samples"], summary["failed"]) == (4, len(ASSERTING_SEEDS))
    return records


def test_a_sweeps_samples_that_hit_an_assertion_fail_and_resume_runs_them(
        tmp_path, monkeypatch, capfd):
    simulate = sweep._simulate

    def asserting(scenario):
        if scenario.random_seed in ASSERTING_SEEDS:
            drake_assertion()
        return simulate(scenario)

    monkeypatch.setattr(sweep, "_simulate", asserting)
    out = tmp_path / "out"
    assert main(_sweep_args(out, "--workers", "1")) == 3
    err = capfd.readouterr().err
    failed = ", ".join(f"seed_{seed}" for seed in ASSERTING_SEEDS)
    assert f"failed: {failed}" in err and "Traceback" not in err
    before = _check_failed_and_went_on(out)
    monkeypatch.setattr(sweep, "_simulate", simulate)  # (what caused it is gone)
    assert main(_sweep_args(out, "--workers", "1", "--resume")) == 0
    after = _records(out)
    assert all(record["status"] == "ok" for record in after.values())
    for seed in set(before) - set(ASSERTING_SEEDS):  # kept as they were
        assert after[seed] == before[seed]


#: Loaded at every interpreter's start (the sweep's and its spawned workers'): the
#: samples of ASSERTING_SEEDS hit Drake's assertion, in the worker that runs them.
HOOK = f"""
import os
if os.environ.get("DRAKE_AERIAL_TEST_ASSERTING_SEEDS"):
    from drake_aerial.experiments import sweep
    simulate, seeds = sweep._simulate, os.environ["DRAKE_AERIAL_TEST_ASSERTING_SEEDS"]

    def asserting(scenario):
        if str(scenario.random_seed) in seeds.split(","):
            from pydrake.multibody.plant import MultibodyPlant
            from pydrake.multibody.tree import RevoluteJoint, SpatialInertia
            plant = MultibodyPlant(0.0)
            body = plant.AddRigidBody("body", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
            RevoluteJoint("joint", plant.world_frame(), body.body_frame(), [0.0, 0.0, 1.0],
                          pos_lower_limit=1.0, pos_upper_limit=-1.0)
        return simulate(scenario)

    sweep._simulate = asserting
"""


def test_in_worker_processes_the_sweep_goes_on_too(tmp_path):
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(HOOK)
    env = dict(os.environ, DRAKE_AERIAL_TEST_ASSERTING_SEEDS=",".join(
        map(str, ASSERTING_SEEDS)), PYTHONPATH=os.pathsep.join(
        [str(hook), *filter(None, [os.environ.get("PYTHONPATH")])]))
    out = tmp_path / "out"
    start = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "drake_aerial.cli", *_sweep_args(
        out, "--workers", "2")], env=env, capture_output=True, text=True,
        timeout=20 * TIME_LIMIT_S)
    assert run.returncode == 3, run.stderr
    assert "Traceback" not in run.stderr and "Failure at" not in run.stderr, run.stderr
    _check_failed_and_went_on(out)
    assert time.monotonic() - start < 20 * TIME_LIMIT_S
