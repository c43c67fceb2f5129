"""The closed loop end to end: convergence, determinism, outputs, trim start, bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.outputs import metrics, time_series
from drake_aerial.simulation.diagram import hover_trim, initial_plant_state
from drake_aerial.simulation.run import simulate

FIGURES = ["fig4_snapshots.png", "fig5_rf_tracking.png", "fig6_joints.png",
           "fig7_ee_position.png", "fig8_ee_attitude_error.png", "fig9_base_force.png"]
METRICS = ["ee_position_error_rms_m", "ee_attitude_error_rms_rad", "ee_position_error_max_m",
           "ee_attitude_error_max_rad", "ee_position_error_final_m",
           "ee_attitude_error_final_rad", "hybrid_jumps", "jump_times_s", "diverged", "seed",
           "inertia_factors", "sim_time_s", "wall_time_s", "realtime_factor"]


def _run(text, name="paper"):
    result = simulate(load_scenario(scenario_name=name, scenario_text=text))
    series = time_series(result)
    return result, series, metrics(result, series)


def test_paper_nominal_converges_to_1e_4():
    _, _, values = _run("{}", name="paper_nominal")
    assert not values["diverged"]
    assert values["ee_position_error_final_m"] <= 1e-4
    assert values["ee_attitude_error_final_rad"] <= 1e-4
    condition = values["condition_28"]
    # Theorem 2's condition (28), k_mu > max eig(dM_f/dt) / 2, holds once converged.
    assert condition["holds_in_window"]
    assert condition["k_mu_min"] > condition["half_max_eig_M_f_dot_window"] > 0
    assert values["unavailable"] == {}


def test_same_seed_same_metrics_other_seed_other_disturbance():
    text = "{duration: 0.4, random_seed: %d}"
    a_result, a_series, a = _run(text % 3)
    _, b_series, b = _run(text % 3)
    _, c_series, c = _run(text % 4)
    for key in ("wall_time_s", "realtime_factor"):
        a.pop(key), b.pop(key)
    assert a == b
    np.testing.assert_array_equal(a_series["disturbance"], b_series["disturbance"])
    assert not np.allclose(a_series["disturbance"], c_series["disturbance"])
    assert a["inertia_factors"] != c["inertia_factors"]
    bound = [2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 0.1, 0.1]  # the paper's, base then joints
    assert np.all(np.abs(a_series["disturbance"]) <= bound)
    assert np.all(np.abs(np.asarray(a["inertia_factors"]) - 1) <= 0.2)


def test_actuators_start_at_trim():
    scenario = load_scenario(scenario_text="{duration: 0.05}")
    closed_loop = build_diagram(scenario)
    result = simulate(scenario, closed_loop=closed_loop)
    _, applied = result.logs["applied"]
    q0, _ = initial_plant_state(resolve(scenario))
    np.testing.assert_allclose(applied[0], hover_trim(closed_loop.controller_parameters, q0),
                               atol=1e-12)
    # Hover trim: F0 carries the weight of the controller's model.
    m = closed_loop.controller_parameters.total_mass
    assert applied[0][1] == pytest.approx(m * 9.81)


def test_simulate_writes_metrics_log_figures_and_graph(tmp_path):
    out, dot = tmp_path / "out", tmp_path / "graph.dot"
    result = subprocess.run(
        [sys.executable, "-m", "drake_aerial.cli", "simulate", "--out", str(out),
         "--graphviz", str(dot), "--scenario_text", "{duration: 0.3, metrics_window_start: 0.1}"],
        capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "EE position error RMS" in result.stdout
    values = json.loads((out / "metrics.json").read_text())
    assert set(METRICS) <= set(values)
    log = np.load(out / "log.npz")
    for key in ("t", "p_WE", "R_WE", "p_WE_d", "R_WE_d", "p_WB", "q_WB", "r", "applied",
                "command", "xi_e", "branch"):
        assert key in log.files, key
    for name in FIGURES:
        assert (out / "figures" / name).read_bytes()[:4] == b"\x89PNG"
    assert "name=shape_controller" in dot.read_text()


def test_default_context_is_the_scenarios_start():
    """A plain Simulator needs no set-up: the default context holds the initial
    configuration, the trim in every actuator state and the seeded disturbance."""
    from pydrake.systems.analysis import Simulator
    from drake_aerial.systems.disturbance import disturbance_samples
    scenario = load_scenario(scenario_text="{duration: 0.05, random_seed: 5}")
    closed_loop = build_diagram(scenario)
    build_diagram(scenario)  # another diagram in the process changes nothing
    simulator = Simulator(closed_loop.diagram)
    simulator.Initialize()
    context = simulator.get_context()
    plant = closed_loop.plant
    q0, v0 = initial_plant_state(resolve(scenario))
    np.testing.assert_array_equal(plant.GetPositions(plant.GetMyContextFromRoot(context)), q0)
    actuators = closed_loop.actuation.actuators
    applied = actuators.GetOutputPort("applied").Eval(
        actuators.GetMyContextFromRoot(context))
    np.testing.assert_allclose(applied, hover_trim(closed_loop.controller_parameters, q0),
                               rtol=1e-14)
    disturbance = closed_loop.actuation.disturbance
    first = disturbance.get_output_port().Eval(disturbance.GetMyContextFromRoot(context))
    expected = disturbance_samples(scenario.disturbance, 2, 5, scenario.duration)
    np.testing.assert_array_equal(first, expected[0])
    simulator.AdvanceTo(0.025)
    np.testing.assert_array_equal(disturbance.get_output_port().Eval(
        disturbance.GetMyContextFromRoot(context)), expected[2])
