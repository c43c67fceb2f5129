"""Hostile and careless input, class by class: malformed or oversized YAML in every file
and text, files a scenario names, sizes beyond their bounds, values that would overflow,
a scenario changed after its diagram was built. Each gives its documented outcome: exit 2,
one line that names the source (file and line, or field, or flag), no traceback, nothing
written, and (for the size checks) an answer within a few seconds.

Also: the delay line against Drake's DiscreteTimeDelay, the divergence policy against the
reference, and the progress monitor (which changes no number).
"""

import io
import math
import time

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource, DiscreteTimeDelay, LinearSystem, Sine, VectorLogSink)

import drake_aerial.simulation.figures  # noqa: F401 - what the commands import, imported
import drake_aerial.visualization.scene  # noqa: F401 - once: the timings are of the checks
from drake_aerial import bounds
from drake_aerial.cli import main
from drake_aerial.model.layouts import positions_layout, velocities_layout
from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.divergence import (
    DIVERGENCE_POSITION_BOUND, DIVERGENCE_STATE_BOUND, within_bounds)
from drake_aerial.simulation.progress import SimulationProgress
from drake_aerial.simulation.run import simulate
from drake_aerial.systems.actuators import Actuators, delay_line
from drake_aerial.systems.config import ActuatorConfig
from drake_aerial.validation import BadInputError

#: An answer to a size check within this (s): the check comes before any work.
FAST = 5.0

# A billion laughs in a few hundred bytes: 10^9 nodes once expanded.
ALIAS_BOMB = "_a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"_{c}: &{c} [{', '.join(['*' + p] * 10)}]\n"
    for p, c in zip("abcdefgh", "bcdefghi")) + "duration: *i\n"


def _fails(capsys, argv, message, out, *, absent=()):
    """Exit 2, one line holding ``message`` (and none of ``absent``), nothing written."""
    start = time.perf_counter()
    assert main(argv + ["--out", str(out)]) == 2
    elapsed = time.perf_counter() - start
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert message in lines[0], lines[0]
    assert "Traceback" not in captured.err
    for text in absent:
        assert text not in captured.err, lines[0]
    assert not out.exists()
    return elapsed, lines[0]


# ----- YAML: every file and text --------------------------------------------------------
MALFORMED = [  # (document, what the one line says), each in a file and inline
    ("paper: {duration: [1, 2}\n", ":1: not valid YAML"),
    ("paper:\n  duration: 0.5\n  duration: 0.3\n", ":3: the key 'duration' appears twice"),
    ("paper: {controller: {kp: ['1', 1, 1]}}\n",
     ":1: paper.controller.kp[0]: must be a number, not a quoted string"),
    ("paper: {duration: \"10\"}\n", ":1: paper.duration: must be a number, not a quoted"),
    ("paper: {disturbance: {enabled: 'true'}}\n", "paper.disturbance.enabled: must be true"),
    ("paper: !!python/object/apply:os.system {args: [ls]}\n", ":1: the tag !!python/object"),
    ("paper:\n  bogus_field: 1\n", ":2: paper: the field 'bogus_field' is not one of"),
    ("paper: {trajectory: !Nope {}}\n", "paper.trajectory: the tag '!Nope' is not one of"),
    ("paper: &a [*a]\n", "an alias refers to a node that contains it"),
    ("paper: {duration: 1.0}\n\0\n", ":2: a NUL byte"),
    ("paper: " + "[" * 100 + "]" * 100 + "\n", ":1: nested deeper than 64 levels"),
]


@pytest.mark.parametrize("document, message", MALFORMED)
def test_a_malformed_scenario_file_is_one_line_with_the_file_and_line(
        tmp_path, capsys, document, message):
    path = tmp_path / "scenarios.yaml"
    path.write_text(document)
    message = message.replace("paper.", "").replace("paper: ", "")
    _, line = _fails(capsys, ["simulate", "--scenario_file", str(path)], message,
                     tmp_path / "out")
    assert f"{path}:" in line


@pytest.mark.parametrize("document, message", [
    ("perturbed: {seed: [1, 2}\n", ":1: not valid YAML"),
    ("perturbed:\n  seed: 1\n  seed: 2\n", ":3: the key 'seed' appears twice"),
    ("perturbed: {base_position: '0.1'}\n", ":1: base_position: must be a number, not a"),
    ("perturbed: !!python/object/apply:os.system {args: [ls]}\n", ":1: the tag !!python"),
    ("perturbed:\n  bogus: 1\n", ":2: the field 'bogus' is not one of Sweep's"),
    ("perturbed: {seed: 1}\n\0", ":2: a NUL byte"),
    ("perturbed: " + "[" * 100 + "]" * 100 + "\n", ":1: nested deeper than 64 levels"),
])
def test_a_malformed_sweep_file_is_one_line_with_the_file_and_line(
        tmp_path, capsys, document, message):
    path = tmp_path / "sweeps.yaml"
    path.write_text(document)
    _, line = _fails(capsys, ["sweep", "--samples", "2", "--sweep_file", str(path)],
                     message, tmp_path / "out")
    assert f"{path}:" in line


@pytest.mark.parametrize("text, message", [
    ("{duration: 0.5, duration: 0.3}", "scenario_text:1: the key 'duration' appears twice"),
    ("{controller: {kp: ['1', 1, 1]}}", "controller.kp[0]: must be a number, not a quoted"),
    ("{duration: [1", "not valid YAML: did not find expected"),
    ("{controller: !Foo {kp: [1, 1, 1]}}", "controller: the tag '!Foo' is not allowed here"),
    ("{simulator_config: {integration_scheme: 3}}",
     "simulator_config.integration_scheme: must be a string"),
    ("{random_seed: 1.5}", "random_seed: must be an integer"),
    ("!!python/object:os.system {}", "scenario_text:1: the tag !!python/object"),
    ("[" * 5000, "nest"),  # "nested deeper than 64 levels" (or libyaml's own limit)
    (ALIAS_BOMB, f"more than {bounds.MAX_YAML_NODES} nodes once its aliases are expanded"),
    ("x" * (bounds.MAX_INPUT_BYTES + 1), f"longer than {bounds.MAX_INPUT_BYTES} characters"),
])
def test_a_malformed_scenario_text_fails_fast_on_one_line(tmp_path, capsys, text, message):
    elapsed, _ = _fails(capsys, ["simulate", "--scenario_text", text], message,
                        tmp_path / "out")
    assert elapsed < FAST


def test_a_sweep_text_is_read_as_strictly(tmp_path, capsys):
    _fails(capsys, ["sweep", "--samples", "2", "--sweep_text", "{seed: 1, seed: 2}"],
           "sweep_text:1: the key 'seed' appears twice", tmp_path / "out")


def test_anchors_and_merge_keys_still_read():
    scenario = load_scenario(scenario_text=(
        "{_base: &base {duration: 0.25}, controller: {<<: {k_xi: 5.0}, k_omega: 2.0}}"))
    assert scenario.controller.k_xi == 5.0 and scenario.controller.k_omega == 2.0


# ----- knots_file: bounded, relative to its scenario file, never quoted -----------------
SECRET = "hunter2-not-to-be-shown"


@pytest.mark.parametrize("contents, message", [
    (f"root:{SECRET}:19000:0:99999:7:::\nbin:{SECRET}:19000::::::\n",
     ":1: trajectory: the field (not shown) is not one of PoseKnots's"),
    (f"{SECRET} {SECRET}\n", ":1: trajectory: must be a mapping of PoseKnots fields"),
    (f"times: [0, 1]\n{SECRET}: 1\n", ":2: trajectory: the field (not shown) is not one of"),
    (f"times: [0, {SECRET}]\n", ":1: trajectory.times[1]: must be a number"),
    (f"times: ['{SECRET}', 1]\n", ":1: trajectory.times[0]: must be a number, not a quoted"),
    (f"times: [0, 1\n{SECRET}\n", "not valid YAML"),
    (f"times: [0, 1]\ntimes: [{SECRET}]\n", ":2: the key (not shown) appears twice"),
    (f"times: !!python/name:{SECRET} []\n", ":1: the tag !!python/name is not allowed"),
])
def test_a_knots_file_error_names_the_field_and_line_never_the_contents(
        tmp_path, capsys, contents, message):
    knots = tmp_path / "secret.yaml"
    knots.write_text(contents)
    text = f"{{trajectory: !PoseKnots {{knots_file: '{knots}'}}}}"
    _fails(capsys, ["simulate", "--scenario_text", text], message, tmp_path / "out",
           absent=(SECRET, "hunter2"))


def test_a_huge_knots_file_is_refused_unread(tmp_path, capsys):
    knots = tmp_path / "huge.yaml"
    with open(knots, "wb") as f:  # 200 MB, sparse
        f.truncate(200 * 1024 * 1024)
    text = f"{{trajectory: !PoseKnots {{knots_file: '{knots}'}}}}"
    elapsed, _ = _fails(capsys, ["simulate", "--scenario_text", text],
                        f"is larger than {bounds.MAX_INPUT_BYTES} bytes", tmp_path / "out")
    assert elapsed < FAST


def test_a_knots_file_that_is_not_a_regular_file_is_refused(tmp_path, capsys):
    _fails(capsys, ["simulate", "--scenario_text",
                    "{trajectory: !PoseKnots {knots_file: /dev/zero}}"],
           "trajectory.knots_file='/dev/zero' is not a regular file", tmp_path / "out")


def test_a_relative_knots_file_is_relative_to_its_scenario_file(tmp_path, monkeypatch):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    (folder / "knots.yaml").write_text(
        "times: [0.0, 2.0]\npositions: [[1.3, 0, 0], [1.4, 0, 0]]\nrpy: [[0,0,0],[0,0,0]]\n")
    (folder / "mine.yaml").write_text(
        "mine: {duration: 2.0, trajectory: !PoseKnots {knots_file: knots.yaml}}\n")
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    scenario = load_scenario(filename="scenarios/mine.yaml", scenario_name="mine")
    assert scenario.trajectory.knots_file == str(folder / "knots.yaml")
    assert scenario.trajectory.knots().positions[1] == [1.4, 0.0, 0.0]
    # In --scenario_text, relative to the working folder.
    with pytest.raises(BadInputError, match="knots_file='knots.yaml' does not exist"):
        load_scenario(scenario_text="{duration: 2.0, trajectory: !PoseKnots "
                                    "{knots_file: knots.yaml}}")


# ----- sizes: every bound checked before work -------------------------------------------
@pytest.mark.parametrize("argv, message", [
    (["simulate", "--scenario_text", "{duration: 0.01, controller: {control_period: 1e-7}}"],
     "actuators.delay=0.0015 is 1.5e+04 control periods"),
    (["simulate", "--scenario_text", "{controller: {control_period: 1e-9}, "
                                     "actuators: {delay_enabled: false}}"],
     "controller.control_period=1e-09 gives 1e+10 control ticks"),
    (["simulate", "--scenario_text", "{actuators: {delay: 5.0}}"],
     "actuators.delay=5.0 is 5.12e+03 control periods"),
    (["simulate", "--scenario_text", "{actuators: {delay: 1e6}}"], "actuators.delay=1000000.0"),
    (["simulate", "--scenario_text", "{log_period: 1e-9}"],
     "log_period=1e-09 gives 1e+10 logged samples"),
    (["simulate", "--scenario_text", "{simulator_config: {max_step_size: 1e-300}}"],
     "simulator_config.max_step_size=1e-300 gives 1e+301 integrator steps"),
    (["simulate", "--scenario_text", "{simulator_config: {target_realtime_rate: 1e-6}}"],
     "simulator_config.target_realtime_rate=1e-06 paces"),
    (["simulate", "--scenario_text", "{duration: 1e9}"], "duration=1000000000.0 is beyond"),
    (["plan", "--time_step", "1e-9"], "time_step=1e-09 gives 1e+10 plan samples"),
    (["plan", "--scenario_text", "{plan_time_step: 1e-9}"], "plan_time_step=1e-09 gives"),
    (["sweep", "--seeds", "0..4294967295"], "--seeds='0..4294967295' is 4294967296 seeds"),
    (["sweep", "--samples", "10000000"], "--samples=10000000 is more than"),
])
def test_a_size_beyond_its_bound_is_refused_before_work(tmp_path, capsys, argv, message):
    assert _fails(capsys, argv, message, tmp_path / "out")[0] < FAST


@pytest.mark.parametrize("text, message", [
    ("{controller: {kp: [1e308, 1e308, 1e308]}}", "controller.kp[0]=1e+308 is beyond the bound"),
    ("{controller: {k_xi: 1e300}}", "controller.k_xi=1e+300 is beyond the bound"),
    ("{custom_model: {base: {mass: 1e300}, links: [{}]}}", "custom_model.base.mass=1e+300"),
    ("{custom_model: {base: {mass: 1e-300}, links: [{}]}}", "base.mass=1e-300 is below"),
    ("{custom_model: {links: [{inertia: [1e-30, 1e-30, 1e-30]}]}}",
     "links[0].inertia=[1e-30, 1e-30, 1e-30]: principal moments below"),
    ("{custom_model: {links: [{inertia: [1e300, 1e300, 1e300]}]}}",
     "custom_model.links[0].inertia[0]=1e+300 is beyond"),
    ("{disturbance: {amplitude: [1e12, 2, 2, .2, .2, .2, .1]}}",
     "disturbance.amplitude[0]=1000000000000.0 is beyond"),
])
def test_a_value_that_would_overflow_is_refused_with_its_field(tmp_path, capsys, text,
                                                               message):
    assert _fails(capsys, ["simulate", "--scenario_text", text], message,
                  tmp_path / "out")[0] < FAST


# ----- the Python API: a scenario is frozen when its diagram is built -------------------
@pytest.mark.parametrize("change, field", [
    (lambda s: s.controller.kp.__setitem__(0, 99.0), "controller.kp[0]"),
    (lambda s: setattr(s, "duration", -5.0), "duration"),
    (lambda s: setattr(s, "duration", math.nan), "duration"),
    (lambda s: setattr(s.disturbance, "enabled", False), "disturbance.enabled"),
])
def test_a_scenario_changed_after_build_diagram_is_refused(change, field):
    scenario = load_scenario(scenario_text="{duration: 0.01}")
    closed_loop = build_diagram(scenario)
    change(scenario)
    with pytest.raises(BadInputError) as error:
        simulate(scenario, closed_loop=closed_loop)
    assert f"(in {field})" in str(error.value) and "\n" not in str(error.value)
    # The closed loop holds what it was built from: that copy still runs.
    assert simulate(closed_loop.scenario, closed_loop=closed_loop).sim_time == 0.01


def test_a_drake_assertion_is_a_runtime_error_not_system_exit():
    scenario = load_scenario(scenario_text="{duration: 0.01}")
    closed_loop = build_diagram(scenario)
    # Behind the API's back: the run's scenario and the copy it checks against, both.
    for changed in {id(s): s for s in (closed_loop.scenario, closed_loop.resolved.source)
                    if s is not None}.values():
        changed.duration = -5.0
    with pytest.raises(RuntimeError, match="boundary_time"):
        simulate(closed_loop.scenario, closed_loop=closed_loop)


# ----- the delay line: O(N), Drake's one-tick semantics ---------------------------------
def _delayed(system, period: float) -> np.ndarray:
    builder = DiagramBuilder()
    source = builder.AddSystem(Sine(np.array([1.0, 2.0, 3.0]), np.array([3.0, 5.0, 7.0]),
                                    np.array([0.1, 0.2, 0.3])))
    delay = builder.AddSystem(system)
    builder.Connect(source.get_output_port(0), delay.get_input_port())
    log = builder.AddSystem(VectorLogSink(3, period))
    builder.Connect(delay.get_output_port(), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.5)
    return log.FindLog(simulator.get_context()).data()


def _dense_shift_register(steps: int, size: int, period: float) -> LinearSystem:
    """The delay line as one LinearSystem of dense (N size)^2 matrices (its form of old)."""
    total = steps * size
    B = np.zeros((total, size))
    B[:size] = np.eye(size)
    C = np.zeros((size, total))
    C[:, total - size:] = np.eye(size)
    return LinearSystem(A=np.eye(total, k=-size), B=B, C=C, D=np.zeros((size, size)),
                        time_period=period)


@pytest.mark.parametrize("steps", [1, 2, 7, 64])
def test_the_delay_line_is_the_dense_shift_register_and_drakes_delay(steps):
    period = 1.0 / 1024.0
    ours = _delayed(delay_line(steps=steps, size=3, period=period), period)
    dense = _delayed(_dense_shift_register(steps, 3, period), period)
    np.testing.assert_array_equal(ours, dense)  # copies of the same samples
    assert np.count_nonzero(ours[:, :steps + 1]) == 3  # the first input, N ticks late
    if steps > 1:  # Drake's buffer holds one sample more than its count of steps
        drakes = _delayed(DiscreteTimeDelay(period, steps - 1, 3), period)
        np.testing.assert_array_equal(ours, drakes)


def test_the_delay_line_state_grows_linearly():
    sizes = {}
    for steps in (8, 64):
        context = delay_line(steps=steps, size=7, period=1e-3).CreateDefaultContext()
        sizes[steps] = context.num_total_states()
    assert sizes == {8: 56, 64: 448}


@pytest.mark.parametrize("delay", [0.0015, 0.02])  # 1 and 20 periods
def test_a_default_context_of_the_actuators_holds_the_trim_in_every_sample(delay):
    trim = np.arange(1.0, 8.0)
    actuators = Actuators(config=ActuatorConfig(delay=delay, lag_enabled=False), size=7,
                          control_period=1.0 / 1024.0, trim=trim)
    builder = DiagramBuilder()
    system = builder.AddSystem(actuators)
    source = builder.AddSystem(ConstantVectorSource(np.zeros(7)))
    builder.Connect(source.get_output_port(), system.GetInputPort("command"))
    log = builder.AddSystem(VectorLogSink(7, 1.0 / 1024.0))
    builder.Connect(system.GetOutputPort("applied"), log.get_input_port())
    simulator = Simulator(builder.Build())
    steps = actuators.delay_steps
    simulator.AdvanceTo((steps + 2) / 1024.0)
    applied = log.FindLog(simulator.get_context()).data()
    np.testing.assert_array_equal(applied[:, :steps], np.tile(trim[:, None], (1, steps)))
    np.testing.assert_array_equal(applied[:, steps + 1], np.zeros(7))  # then the command


# ----- divergence: judged against the reference -----------------------------------------
def _state(p_WB=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), n=2) -> np.ndarray:
    q = positions_layout(n).pack(quaternion_WB=[1.0, 0.0, 0.0, 0.0], p_WB=p_WB,
                                 r=np.zeros(n))
    v = velocities_layout(n).pack(w_WB_W=w, v_WB_W=np.zeros(3), rdot=np.zeros(n))
    return np.concatenate([q, v])


@pytest.mark.parametrize("x, p_reference, within", [
    (_state(p_WB=(0.0, 0.0, -5000.0)), [0.0, 0.0, -5000.5], True),   # far, tracking
    (_state(p_WB=(0.0, 0.0, 0.0)), [0.0, 0.0, -2 * DIVERGENCE_POSITION_BOUND], False),
    (_state(p_WB=(0.0, 0.0, -1100.0)), [1.0, 0.0, -1099.0], True),   # a long screw
    (_state(w=(0.0, 2 * DIVERGENCE_STATE_BOUND, 0.0)), [0.0, 0.0, 0.0], False),
    (_state(p_WB=(math.nan, 0.0, 0.0)), [0.0, 0.0, 0.0], False),
    (_state(w=(math.inf, 0.0, 0.0)), [0.0, 0.0, 0.0], False),
])
def test_divergence_is_judged_against_the_reference(x, p_reference, within):
    assert within_bounds(x, np.asarray(p_reference)) is within


def test_a_run_far_from_the_origin_is_not_diverged():
    # The paper's law on a reference 5 km below the origin, the base starting on it: the
    # absolute bound of old stopped this at the first tick.
    result = simulate(load_scenario(scenario_name="paper_nominal", scenario_text=(
        "{duration: 0.05, trajectory: !ScrewTrajectory {offset: [-2.0, 0.0, -5000.0]}, "
        "initial_base_position: [1.0, 0.0, -5000.0]}")))
    assert not result.diverged and result.sim_time == 0.05


# ----- progress: a monitor that reads the time ------------------------------------------
def test_progress_lines_report_the_eta_and_change_no_number():
    scenario = load_scenario(scenario_text="{duration: 0.05}")
    plain = simulate(scenario)
    closed_loop = build_diagram(scenario)
    from drake_aerial.simulation import run
    simulator, monitor = run.make_simulator(closed_loop)
    stream = io.StringIO()
    progress = SimulationProgress(0.05, stream=stream, delay=0.0, period=0.0)
    simulator.set_monitor(progress)
    simulator.Initialize()
    simulator.AdvanceTo(0.05)
    lines = stream.getvalue().splitlines()
    assert progress.lines == len(lines) > 10
    assert lines[-1].startswith("simulate: ") and "of 0.05 s simulated" in lines[-1]
    assert "ETA" in lines[-1]
    reported = run.collect_result(closed_loop, simulator)
    for name, (times, data) in plain.logs.items():
        np.testing.assert_array_equal(reported.logs[name][0], times)
        np.testing.assert_array_equal(reported.logs[name][1], data)


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_on_a_terminal_is_a_bar_with_the_remaining_time():
    scenario = load_scenario(scenario_text="{duration: 0.02}")
    closed_loop = build_diagram(scenario)
    from drake_aerial.simulation import run
    simulator, _ = run.make_simulator(closed_loop)
    stream = _Terminal()
    progress = SimulationProgress(0.02, stream=stream, delay=0.0)
    simulator.set_monitor(progress)
    simulator.Initialize()
    simulator.AdvanceTo(0.02)
    progress.close()
    text = stream.getvalue()
    assert progress.lines == 0 and "simulate:" in text and "/0.02 s [" in text, text
    assert "<" in text.split("/0.02 s [")[-1]  # elapsed<remaining
