"""controller.implementation: fused runs the same tick as the block diagram: every log
array and every metric (but the wall clock's) is the blocks' to the bit, on every
shipped scenario it runs; what it does not run is refused in one line naming it."""

import math
import os

import numpy as np
import pytest

from drake_aerial.loop.controller import FUSED_REFUSED, fused_refusal
from drake_aerial.scenario import load_scenario, scenario_names
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.run import simulate
from drake_aerial.systems.fused_controller import FusedController
from drake_aerial.validation import BadInputError

SLOW = os.environ.get("DRAKE_AERIAL_SLOW_TESTS") == "1"

#: The metrics of the wall clock: they differ between any two runs.
WALL_CLOCK = ("wall_time_s", "realtime_factor")

#: Shipped scenarios the fused controller runs (the others are refused: below).
FUSED = [name for name in scenario_names()
         if fused_refusal(load_scenario(scenario_name=name)) is None]

#: Short runs by default (hybrid_demo whole: its jump is at 25 ms, its window at 4 s).
SHORT = 1.0


def _run(name: str, implementation: str, duration=None, text: str = "{}"):
    scenario = load_scenario(scenario_name=name, scenario_text=text)
    if duration is not None:
        scenario.duration = min(duration, scenario.duration)
    scenario.controller.implementation = implementation
    result = simulate(scenario)
    series = time_series(result)
    return result, series, metrics(result, series)


def _same_metrics(a, b, path=""):
    """Exactly equal (a NaN equal to a NaN), but the wall clock's."""
    if isinstance(a, dict) and isinstance(b, dict):
        assert sorted(a) == sorted(b), path
        for key in a:
            if key not in WALL_CLOCK:
                _same_metrics(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, float) and isinstance(b, float) and math.isnan(a):
        assert math.isnan(b), path
    else:
        assert a == b, (path, a, b)


def _assert_bit_identical(name, duration=None, text="{}"):
    blocks = _run(name, "blocks", duration, text)
    fused = _run(name, "fused", duration, text)
    assert isinstance(fused[0].closed_loop.controller, FusedController)
    assert fused[0].closed_loop.inverse is None
    assert sorted(blocks[0].logs) == sorted(fused[0].logs)
    for key, (times, data) in blocks[0].logs.items():
        assert np.array_equal(times, fused[0].logs[key][0]), key
        assert np.array_equal(data, fused[0].logs[key][1]), key
    assert sorted(blocks[1]) == sorted(fused[1])
    for key, value in blocks[1].items():
        assert np.array_equal(np.asarray(value), np.asarray(fused[1][key])), key
    _same_metrics(blocks[2], fused[2])
    assert blocks[0].jumps == fused[0].jumps
    assert blocks[0].sim_time == fused[0].sim_time
    # The ports the rest of the diagram (and a user) reads, at the end of the run.
    for name in ("u", "shape_diagnostics", "F_d_derivatives", "y2_derivatives"):
        assert np.array_equal(*[_port_at_end(run[0], name) for run in (blocks, fused)]), name
    return blocks, fused


def _port_at_end(result, name):
    """The controller's output port ``name`` (the flatness inverse's y2_derivatives for the
    blocks) in the run's final context."""
    closed_loop = result.closed_loop
    system = closed_loop.controller
    if name == "y2_derivatives" and closed_loop.inverse is not None:
        system = closed_loop.inverse
    context = system.GetMyContextFromRoot(result.simulator.get_context())
    return system.GetOutputPort(name).Eval(context)


def test_the_fused_controller_runs_most_shipped_scenarios():
    assert {"paper", "three_joint", "waypoints", "hybrid_demo", "paper_urdf",
            "paper_rotors", "inspector", "hexarotor_arm", "paper_sensed"} <= set(FUSED)


@pytest.mark.parametrize("name", FUSED)
def test_fused_logs_and_metrics_are_the_blocks_bit_for_bit(name):
    duration = None if name == "hybrid_demo" else SHORT
    blocks, _ = _assert_bit_identical(name, duration)
    if name == "hybrid_demo":  # the jump is taken, through the witness, in both
        assert len(blocks[0].jumps) == 1


@pytest.mark.skipif(not SLOW, reason="whole shipped runs: set DRAKE_AERIAL_SLOW_TESTS=1")
@pytest.mark.parametrize("name", FUSED)
def test_fused_logs_and_metrics_are_the_blocks_bit_for_bit_on_whole_runs(name):
    _assert_bit_identical(name)


@pytest.mark.parametrize("name, text", [
    ("paper_urdf", "{joint_stops: {enabled: true}}"),   # the stops on the plant
    ("wall_push", "{force_task: null, compensation: {force_observer: false, "
                  "torque_observer: false}}"),       # a world to touch, the wrist sensor
    ("paper", "{disturbance: null, uncertainty: null, controller: {ki: [0, 0, 0], "
              "ki_r: [0, 0], lag_compensation_lead: null}}"),  # no integral, no lead
    ("paper", "{duration: 2.0, trajectory: !PoseKnots {times: [0, 2], positions: "
              "[[1.3, 0, 0], [1.4, 0, 0.1]], rpy: [[0, 0, 0], [0, 0, 0.2]]}}"),  # Drake's
])
def test_features_beside_the_shipped_scenarios(name, text):
    _assert_bit_identical(name, SHORT, text)


@pytest.mark.parametrize("period, folded", [(0.001, False), (1.0 / 512.0, True)])
def test_other_control_periods(period, folded):
    """1/1000 s: the branch update keeps its own event at 1/128 s; 1/512 s: it is folded
    into every 4th tick. The numbers are the blocks' either way."""
    blocks, fused = _assert_bit_identical(
        "paper", 0.5, f"{{controller: {{control_period: {period!r}}}}}")
    assert (fused[0].closed_loop.controller._branch_every is not None) == folded


def test_a_diverging_run_stops_at_the_same_tick():
    """A divergence check on a run that leaves the bounds (a far start)."""
    blocks, fused = _assert_bit_identical(
        "paper", 3.0, "{controller: {acceleration_limit: .inf, kp: [900, 900, 900], "
        "kv: [1.0, 1.0, 1.0]}, initial_base_position: [3.0, 2.0, 1.0]}")
    assert blocks[0].diverged and fused[0].diverged
    assert fused[0].sim_time < 3.0  # stopped by the tick's check


@pytest.mark.parametrize("name", sorted(set(scenario_names()) - set(FUSED)))
def test_a_scenario_the_fused_controller_does_not_run_is_refused_in_one_line(name):
    refused = fused_refusal(load_scenario(scenario_name=name))
    assert refused in [feature for _, feature in FUSED_REFUSED]
    with pytest.raises(BadInputError) as error:
        load_scenario(scenario_name=name,
                      scenario_text="{controller: {implementation: fused}}")
    message = str(error.value)
    assert "\n" not in message and refused in message, message


def test_every_refused_feature_is_refused_by_name():
    texts = {
        "controller.control_period = 0": "{controller: {control_period: 0.0, ki: [0, 0, 0],"
        " ki_r: [0, 0]}, actuators: {delay: 0.0}}",
        "compensation": "{controller: {ki: [0, 0, 0], ki_r: [0, 0]}, "
        "compensation: {force_observer: true, time_constant: 0.05}}",
    }
    for feature, text in texts.items():
        scenario = load_scenario(scenario_name="paper", scenario_text=text)
        assert fused_refusal(scenario).startswith(feature)
    assert fused_refusal(load_scenario(scenario_name="wall_push")).startswith("compensation")
    no_observer = load_scenario(scenario_name="wall_push", scenario_text=(
        "{compensation: {force_observer: false, torque_observer: false}}"))
    assert fused_refusal(no_observer).startswith("force_task")
    assert fused_refusal(load_scenario(scenario_name="paper")) is None


def test_an_unknown_implementation_is_one_line_naming_the_choices():
    with pytest.raises(BadInputError, match=r"^controller\.implementation='fast' must be "
                                            r"one of blocks, fused$"):
        load_scenario(scenario_name="paper",
                      scenario_text="{controller: {implementation: fast}}")


def test_simulate_takes_the_option_and_writes_the_same_log_and_metrics(tmp_path, capsys):
    import json

    from drake_aerial.cli import main
    text = "{duration: 0.3, metrics_window_start: 0.1}"
    outs = {}
    for name, flags in (("blocks", ()), ("fused", ("--implementation", "fused"))):
        outs[name] = tmp_path / name
        assert main(["simulate", "--scenario_name", "three_joint", "--scenario_text", text,
                     "--out", str(outs[name]), *flags]) == 0
    logs = [np.load(outs[name] / "log.npz") for name in ("blocks", "fused")]
    assert sorted(logs[0].files) == sorted(logs[1].files)
    for key in logs[0].files:
        assert np.array_equal(logs[0][key], logs[1][key]), key
    values = [json.loads((outs[name] / "metrics.json").read_text())
              for name in ("blocks", "fused")]
    _same_metrics(values[0], values[1])
    capsys.readouterr()
    assert main(["simulate", "--scenario_name", "paper_compensated", "--implementation",
                 "fused", "--out", str(tmp_path / "refused")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not run compensation" in err[0], err
    assert not (tmp_path / "refused" / "metrics.json").exists()


def _cascade_at(time: float):
    """The fused controller's cascade and its inputs (x, y2, integral, memory) at a tick
    of a paper run."""
    from drake_aerial.simulation.run import make_simulator
    from drake_aerial.simulation.diagram import build_diagram
    from drake_aerial.systems.fused_controller import INTEGRAL, R1A, SHAPE_MEMORY
    scenario = load_scenario(scenario_name="paper")
    scenario.controller.implementation = "fused"
    closed_loop = build_diagram(scenario)
    simulator, _ = make_simulator(closed_loop)
    simulator.Initialize()
    simulator.AdvanceTo(time)
    controller = closed_loop.controller
    context = controller.GetMyContextFromRoot(simulator.get_context())
    memory = context.get_discrete_state().value(controller.memory_state_index()).copy()
    cascade = controller._cascade
    x = controller.get_input_port(0).Eval(context)
    y2 = cascade.proposition1(context.get_time(), memory[R1A])[0]
    return cascade, x, y2, memory[INTEGRAL].copy(), memory[SHAPE_MEMORY].copy()


def test_the_laws_in_one_call_are_the_blocks_kernels_called_one_by_one():
    from drake_aerial.control import cascade_kernel, locked_kernel, shape_kernel
    from drake_aerial.planning.flatness import FORCE_MARGIN_MIN
    cascade, x, y2, integral, memory = _cascade_at(4.0)  # inside the integral zone
    M, bias = cascade.decomposition.mass_matrix_and_bias(x)
    args = (cascade.locked_constants, cascade.shape_constants, cascade.geometry)
    status, margin, next_integral, command, diagnostics, next_memory = \
        cascade_kernel.laws_tick(x, y2, integral, memory, M, bias, True, True,
                                 cascade.config.control_period, FORCE_MARGIN_MIN, *args)
    rate, stepped = locked_kernel.integral_step(x, y2, integral.copy(), args[0], args[2],
                                                cascade.config.control_period)
    F_d, _, _ = locked_kernel.locked_tick(x, y2, integral.copy(), args[0], args[2])
    expected = shape_kernel.shape_tick_on_model(x, y2, F_d.ravel(), M, bias, memory.copy(),
                                                True, args[1], args[2])
    assert status == expected[0] == shape_kernel.OK and margin == expected[1]
    assert np.any(rate != 0.0) and np.array_equal(next_integral, stepped)
    for got, want in zip((command, diagnostics, next_memory), expected[2:]):
        assert np.array_equal(got, want)
    # Held: the integral as it was.
    held = cascade_kernel.laws_tick(x, y2, integral, memory, M, bias, False, True,
                                    cascade.config.control_period, FORCE_MARGIN_MIN, *args)
    assert np.array_equal(held[2], integral) and np.array_equal(held[3], command)
    # A locked law below its margin: the shape law is not evaluated.
    singular = cascade_kernel.laws_tick(x, y2, integral, memory, M, bias, True, True,
                                        cascade.config.control_period, np.inf, *args)
    assert singular[0] == cascade_kernel.LOCKED_SINGULAR and singular[3].size == 0


def test_the_laws_written_into_work_arrays_are_the_laws_returned():
    from drake_aerial.control import cascade_kernel, shape_kernel
    from drake_aerial.planning.flatness import FORCE_MARGIN_MIN
    cascade, x, y2, integral, memory = _cascade_at(4.0)
    M, bias = cascade.decomposition.mass_matrix_and_bias(x)
    # The flags CascadeTick.laws passes at a tick.
    args = (cascade.integrating_position, cascade.integrating_joints,
            cascade.config.control_period, FORCE_MARGIN_MIN, cascade.locked_constants,
            cascade.shape_constants, cascade.geometry)
    status, margin, next_integral, command, diagnostics, next_memory = \
        cascade_kernel.laws_tick(x, y2, integral, memory, M, bias, *args)
    assert status == shape_kernel.OK
    branches = [0.7, -0.2]
    group = np.concatenate((branches, integral, memory))
    before = group.copy()
    outputs = np.full(command.size, np.nan), np.full(diagnostics.size, np.nan)
    out = np.full(group.size, np.nan)
    assert cascade_kernel.laws_tick_into(*outputs, out, x, y2, group, M, bias,
                                         *args) == (status, margin)
    assert np.array_equal(outputs[0], command) and np.array_equal(outputs[1], diagnostics)
    assert np.array_equal(out[cascade_kernel.TICK_INTEGRAL:],
                          np.concatenate((next_integral, next_memory)))
    assert np.all(np.isnan(out[:cascade_kernel.TICK_INTEGRAL]))   # the branches untouched
    assert np.array_equal(group, before)
    # In place (the tick's: the group read whole before it is written).
    assert cascade_kernel.laws_tick_into(*outputs, group, x, y2, group, M, bias,
                                         *args) == (status, margin)
    assert np.array_equal(group, np.concatenate((branches, next_integral, next_memory)))
    # CascadeTick.laws: the same arrays.
    for value, part in zip(cascade.laws(4.0, x, y2, integral, memory, integrate=True),
                           (next_integral, command, diagnostics, next_memory)):
        assert np.array_equal(value, part)
    with pytest.raises(ValueError, match="not the size"):
        cascade_kernel.laws_tick_into(outputs[0][1:], outputs[1], out, x, y2, before, M,
                                      bias, *args)


def test_the_tick_s_proposition1_is_proposition1_to_the_order_the_laws_read():
    """Each coefficient of a series is a sum over the lower ones: Lemma 1 to order 2 gives
    the whole computation's R0l and r1a there, bit for bit, and p and r2..rn whole; the
    same with the screw's flat output inside the tick's call and on the flat output's own
    call (the path of the other flat outputs)."""
    import copy
    from drake_aerial.planning import flatness_kernels
    from drake_aerial.systems.fused_controller import PHI, R1A
    cascade, _, _, _, memory = _cascade_at(4.0)
    assert cascade.screw is not None   # paper's screw
    generic = copy.copy(cascade)
    generic.screw = None
    layout = cascade.y2_layout
    count = flatness_kernels.LAWS_ROTATION_COUNT
    for t in (0.0, 1.3, 4.0, 7.7):
        full, _ = cascade.proposition1(t, memory[R1A])
        for tick in (cascade, generic):
            for_laws, phi = tick.reference_tick(t, memory[R1A], memory[PHI], False)
            assert phi is None
            assert np.array_equal(layout.block(for_laws, "p"), layout.block(full, "p"))
            for name in ("R0l", "r_f"):
                assert np.array_equal(layout.block(for_laws, name)[:count],
                                      layout.block(full, name)[:count])
                assert np.any(layout.block(full, name)[count:] != 0.0)
            assert not np.any(layout.block(for_laws, "R0l")[count:])
            assert not np.any(layout.block(for_laws, "r_f")[count:, 0])
            assert np.array_equal(layout.block(for_laws, "r_f")[count:, 1:],
                                  layout.block(full, "r_f")[count:, 1:])
        # On a branch tick, Theorem 1's phi as the branch update's.
        expected = cascade.branches(t, cascade.proposition1(t, memory[R1A])[0], memory[PHI])
        for tick in (cascade, generic):
            y2, phi = tick.reference_tick(t, memory[R1A], memory[PHI], True)
            assert [y2[tick.r1a_index], phi] == expected
    y1 = cascade.flat_output(1.3)
    with pytest.raises(ValueError, match="out is not the size of y2"):
        flatness_kernels.proposition1_for_laws(y1, cascade.geometry, memory[R1A],
                                               cascade.rest_offsets, np.zeros(3))
