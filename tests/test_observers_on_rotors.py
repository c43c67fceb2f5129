"""The momentum observers on a rotor platform: their model of the applied input is the
rotor path (the allocation with its thrust bounds, the motors' lag, the delay), so they
estimate the external wrench and not the allocation's error.

The bounds are the observer's own recursion, evaluated on the plant's logs (the plant's
state and the rotors' applied wrench, sampled 8 times per control tick): at tick k the
residual is the mean over the tick of the generalized force the tick's momentum change
asks for, so with the external wrench x(t)

    raw_k - x_k = mean over the tick of g(t),
    COM:   g(t) = a(t) + x(t) - a(t_{k-1}) - x_k,       a = R0 F0 (world),
    shape: g(t) = M_{k-1} M(t)^-1 (b(t) + x(t)) - b(t_{k-1}) - x_k,

b = S_E^T F0 + (tau0, tau_r) - C mu the known generalized force (M mu_dot = b + x). With
G_k the largest |g| over the tick's samples plus the largest change between two of them
(what the samples can miss), the error e_k = est_k - x_k of the filter
est_k = est_{k-1} + alpha (raw_k - est_{k-1}) (clamped to a box holding x: no larger)
obeys, per component,

    |e_k| <= B_k = (1 - alpha) (B_{k-1} + |x_k - x_{k-1}|) + alpha G_k,   B_0 = |x_0|,

the initial error decaying as (1 - alpha)^k = exp(-t_k / T). Nothing of the observer is
reused: the decomposition's M, C mu and S_E come from Drake's MultibodyPlant, the
applied wrench from the plant's own rotor path.
"""

import numpy as np
import pytest

from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.model.layouts import disturbance_layout
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import make_simulator, simulate
from drake_aerial.systems.disturbance import disturbance_samples

PERIOD = 1.0 / 1024.0
SUBSAMPLES = 8
#: The model exact (no model error): the only external wrench is the one a test applies.
EXACT = ("uncertainty: {enabled: false}, log_period: %r" % (PERIOD / SUBSAMPLES))
#: Hovering at the start of wall_push's reference, at rest on it.
HOVER = ("trajectory: !WaypointTrajectory {times: [0, 1], positions: [[1.35, 0, 0], "
         "[1.35, 0, 0]], rpy: [[0, 0, 0], [0, 0, 0]]}, joint_references: [{value: 0.0}], "
         "initial_base_position: [0.9661, 0.0, 0.0], initial_base_rpy: [0, 0, 0], "
         "initial_base_angular_velocity: [0, 0, 0], initial_joints: [0.0, 0.0]")


def _compensated_rotors(text: str):
    """paper_compensated on paper_rotors' hexarotor, with the overrides ``text``."""
    scenario = load_scenario(scenario_name="paper_compensated", scenario_text=text)
    scenario.platform = load_scenario(scenario_name="paper_rotors").platform
    return scenario.validate()


def _logs(result, *names):
    return [np.asarray(result.logs[name][1]) for name in names]


def _expected(decomposition, n, x, wrench):
    """The closed form of a constant base-frame wrench (force and torque at the base
    origin, joint torques): R0 f_B on the COM, S_E^T f_B + (tau_B, tau_joints) on the
    shape system, at the plant state x."""
    layout, d_layout = StateLayout(n), disturbance_layout(n)
    d = decomposition.evaluate(layout.q(x), layout.v(x))
    f_B = d_layout.block(wrench, "force_B")
    tau_B = np.concatenate([d_layout.block(wrench, "torque_B"),
                            d_layout.block(wrench, "tau_r")])
    return d.R_WB @ f_B, d.S_E.T @ f_B + tau_B


def _samples(scenario, states, applied, wrench):
    """Per logged sample: a = R0 F0, x_com, and the shape's (M, b, x_shape)."""
    p = resolve(scenario).parameters
    n = p.n
    decomposition = DynamicsDecomposition(make_plant(p), n)
    layout = StateLayout(n)
    z1, z1_perp = np.asarray(p.z1, float), np.asarray(p.z1_perp, float)
    a, x_com, M, b, x_shape = [], [], [], [], []
    for x, u in zip(states, applied):
        d = decomposition.evaluate(layout.q(x), layout.v(x))
        F0_B = u[0] * z1 + u[1] * z1_perp
        a.append(d.R_WB @ F0_B)
        M.append(d.M)
        b.append(d.S_E.T @ F0_B + u[2:] - d.C_mu)
        if wrench is None:
            x_com.append(np.zeros(3))
            x_shape.append(np.zeros_like(b[-1]))  # the shape system's size
        else:
            f, tau = _expected(decomposition, n, x, wrench)
            x_com.append(f)
            x_shape.append(tau)
    return [np.array(v) for v in (a, x_com, M, b, x_shape)]


def _bounds(alpha, a, x_com, M, b, x_shape):
    """B_k (module docstring) at every tick, for the COM force and the shape system."""
    ticks = range(0, len(a) - 1, SUBSAMPLES)
    B_com, B_shape = [np.abs(x_com[0])], [np.abs(x_shape[0])]
    for k in list(ticks)[1:]:
        s = slice(k - SUBSAMPLES, k + 1)   # the tick's samples, both ends
        start = k - SUBSAMPLES
        g = a[s] + x_com[s] - a[start] - x_com[k]
        G = np.max(np.abs(g), axis=0) + np.max(np.abs(np.diff(g, axis=0)), axis=0)
        B_com.append((1 - alpha) * (B_com[-1] + np.abs(x_com[k] - x_com[start])) + alpha * G)
        M_previous = M[start]
        g = np.array([M_previous @ np.linalg.solve(M[j], b[j] + x_shape[j])
                      for j in range(start, k + 1)]) - b[start] - x_shape[k]
        G = np.max(np.abs(g), axis=0) + np.max(np.abs(np.diff(g, axis=0)), axis=0)
        B_shape.append((1 - alpha) * (B_shape[-1] + np.abs(x_shape[k] - x_shape[start]))
                       + alpha * G)
    return np.array(B_com), np.array(B_shape), list(ticks)


def _check(result, scenario, wrench):
    """The estimate within B_k at every tick; returns (errors, bounds, expected) at the
    ticks, the COM force's and the shape's side by side."""
    estimate, states, applied = _logs(result, "wrench_estimate", "plant_state", "applied")
    a, x_com, M, b, x_shape = _samples(scenario, states, applied, wrench)
    alpha = scenario.compensation.filter_gain(PERIOD)
    B_com, B_shape, ticks = _bounds(alpha, a, x_com, M, b, x_shape)
    # A logger's sample at a tick's time is published before that tick's update: the
    # estimate of tick k is the next sample's.
    ticks = ticks[:-1]
    expected = np.hstack([x_com, x_shape])[ticks]
    error = np.abs(estimate[np.array(ticks) + 1] - expected)
    bound = np.hstack([B_com, B_shape])[:len(ticks)]
    # Round-off of the residual's division by h (1e-3 s) of velocity differences.
    slack = 1e-9 * (1.0 + np.abs(expected))
    assert np.all(error <= bound + slack), np.max(error - bound, axis=0)
    return error, bound, expected


def test_the_observers_model_is_the_rotor_path_sample_for_sample():
    """With the scenario's nominal rotors the model's applied input is the plant's (B f of
    the motors' thrusts, the lagged joint torques) at every time, saturated or not."""
    scenario = _compensated_rotors("{duration: 0.3}")
    closed_loop = build_diagram(scenario)
    diagram = closed_loop.diagram
    model = diagram.GetSubsystemByName("actuator_model")
    names = {s.get_name() for s in model.GetSystems()}
    assert {"rotor_allocation", "motors", "joint_lag", "rotor_wrench"} <= names
    simulator, _ = make_simulator(closed_loop)
    simulator.Initialize()
    context = simulator.get_context()
    allocation = closed_loop.actuation.rotors.allocation
    statuses = []
    for t in np.linspace(0.01, scenario.duration, 12):
        simulator.AdvanceTo(t)
        plant_side = closed_loop.actuation.applied
        system = plant_side.get_system()
        actual = plant_side.Eval(system.GetMyContextFromRoot(context))
        np.testing.assert_array_equal(
            model.GetOutputPort("applied").Eval(model.GetMyContextFromRoot(context)), actual)
        statuses.append(allocation.GetOutputPort("status").Eval(
            allocation.GetMyContextFromRoot(context))[0])
    assert max(statuses) > 0  # the start saturates: the equality holds there too


def test_with_no_external_wrench_the_estimate_stays_near_zero_while_the_rotors_saturate():
    """The paper's start on the hexarotor asks for far more base torque than the rotors
    make: the allocation is outside the envelope at most ticks, and the thrusts the laws
    asked for are not the ones made. With the exact model and no disturbance the
    external wrench is zero, and the estimate stays within the recursion's bound of it;
    an observer fed the asked-for wrench would hold the allocation's error instead."""
    scenario = _compensated_rotors("{duration: 0.6, disturbance: {enabled: false}, %s}"
                                   % EXACT)
    result = simulate(scenario)
    assert not result.diverged
    error, bound, _ = _check(result, scenario, None)
    status, command, applied = _logs(result, "allocation_status", "command", "applied")
    ticks = slice(0, None, SUBSAMPLES)
    assert np.mean(status[ticks, 0] > 0) > 0.5
    # The allocation's error (the asked-for F0 and tau0 one tick before, the delay,
    # against the rotors' wrench) is what an observer of the asked-for input would read;
    # the bound on the estimate is a small fraction of it.
    missing = np.abs(command[:-SUBSAMPLES, :5] - applied[SUBSAMPLES:, :5])
    assert np.max(missing[:, :2]) > 20 * np.max(bound[:, :3])
    assert np.max(missing[:, 2:]) > 20 * np.max(bound[:, 3:6])


def test_a_constant_external_wrench_is_estimated_after_settling():
    """Hovering on the hexarotor (10 ms motors, thrusts in [0, 10] N) under a constant
    base-frame wrench (the disturbance's first sample, held for the whole run): after
    five time constants the estimate is within exp(-5) of the initial error plus the
    recursion's tick terms, under 2 % of the wrench."""
    text = ("{duration: 0.3, disturbance: {sample_interval: 100.0}, %s, %s}"
            % (EXACT, HOVER))
    scenario = _compensated_rotors(text)
    n = resolve(scenario).n
    wrench = disturbance_samples(scenario.disturbance, n, scenario.random_seed,
                                 scenario.duration)[0]
    result = simulate(scenario)
    assert not result.diverged
    error, bound, expected = _check(result, scenario, wrench)
    T = scenario.compensation.time_constant
    settled = np.arange(len(bound)) * PERIOD >= 5 * T
    # The bound's decaying part is exp(-5) |x_0| = 0.7 % of it; the rest is the ticks'
    # (the applied wrench moving while the laws take the estimate up), under 2 % of the
    # COM force and 3 % of the shape system's generalized force (norms) once settled.
    size = np.max(np.abs(expected), axis=0)
    for part, share in ((slice(0, 3), 0.02), (slice(3, None), 0.03)):
        worst = np.max(np.linalg.norm(bound[settled, part], axis=1))
        assert worst <= share * np.linalg.norm(size[part]), (worst, size[part])
    # Not trivially met: the wrench is a sizeable share of each estimate's clamp.
    assert np.min(size[:3]) > 0.2 and np.max(size[3:6]) > 0.05, size


@pytest.mark.parametrize("text", ["{}", "{force_task: {force_source: observer}}"])
def test_a_force_task_on_rotors_builds_its_observer_on_the_rotor_model(text):
    """wall_push_rotors, with the wrist sensor (as shipped) or the observer as the loop's
    force source: the observer's model of the input has the allocation and the motors."""
    scenario = load_scenario(scenario_name="wall_push_rotors", scenario_text=text)
    diagram = build_diagram(scenario).diagram
    model = diagram.GetSubsystemByName("actuator_model")
    assert {"rotor_allocation", "motors"} <= {s.get_name() for s in model.GetSystems()}
    names = {s.get_name() for s in diagram.GetSystems()}
    assert ("observer_force" in names) == (scenario.force_task.force_source == "observer")
