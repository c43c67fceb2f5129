"""The delay margins of the shape law's channels (sensing.margins) against what they did
not compute: the closed form of a PD loop with a delay, the exact discretisation of the
sampled loop (its eigenvalues), the joint filter's own steps, and the closed loop run
on the estimate (the edge of the joint filter's bandwidth)."""

import math

import numpy as np
import pytest

from drake_aerial.experiments.sensing_margins import channel_margins
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.sensing.joint_filter import JointFilter, alpha_beta_gains
from drake_aerial.sensing.margins import (
    Actuation, Channel, delay_margin, greatest_stable, joint_filter_response, scaled)

#: The paper's attitude channel and joint 2's (docs/design.md §20's inertias).
ATTITUDE = Channel(inertia=0.0302, stiffness=20.0, damping=3.0)
JOINT_2 = Channel(inertia=3.78e-4, stiffness=2.0, damping=0.08)
PAPER_ACTUATION = Actuation(control_period=1.0 / 1024.0, delay_steps=1,
                            lag_time_constant=0.041, lead=0.041, pole=0.01)


@pytest.mark.parametrize("channel", [ATTITUDE, JOINT_2])
def test_a_pd_loop_with_a_delay_has_the_closed_form_margin(channel):
    """I s^2 + (k_d s + k) e^{-s d} = 0: |k + i k_d w| = I w^2 at the crossover
    w_c^2 = (a^2 + sqrt(a^4 + 4 b^2)) / 2 (a = k_d / I, b = k / I), PM = atan(a w_c / b),
    d_max = PM / w_c. A hold of h adds h/2 of delay (and a gain sinc(w h / 2), 1 to
    (w_c h)^2 / 24 ~ 1e-11 here)."""
    h = 1e-7
    a, b = channel.damping / channel.inertia, channel.stiffness / channel.inertia
    w_c = math.sqrt(0.5 * (a * a + math.sqrt(a**4 + 4.0 * b * b)))
    expected = math.atan(a * w_c / b) / w_c
    margin = delay_margin(channel, Actuation(control_period=h))
    assert margin.crossover == pytest.approx(w_c, rel=1e-9)
    assert margin.delay_margin + 0.5 * h == pytest.approx(expected, rel=1e-9)


def _expm(M: np.ndarray) -> np.ndarray:
    """exp(M) by scaling and squaring of the Taylor series (to double precision)."""
    scale = max(0, int(math.ceil(math.log2(max(np.abs(M).sum(axis=1).max(), 1e-300)))) + 1)
    A = M / 2.0**scale
    term, total = np.eye(len(M)), np.eye(len(M))
    for k in range(1, 30):
        term = term @ A / k
        total = total + term
    for _ in range(scale):
        total = total @ total
    return total


def _sampled_loop_radius(channel: Channel, act: Actuation, extra_steps: int) -> float:
    """The spectral radius of the exact sampled loop on the true state: the law's
    command held over h, delayed act.delay_steps + extra_steps periods, through the lead
    (1 + T_lead s) / (1 + T_pole s) and the lag 1 / (1 + tau s) into I e'' = torque."""
    h, tau, lead, pole = (act.control_period, act.lag_time_constant, act.lead, act.pole)
    # Continuous states (e, e', x_lead, torque), input u held: x_lead' = (u - x_lead)/pole,
    # lead output y = x_lead + lead x_lead' = (lead/pole) u + (1 - lead/pole) x_lead,
    # torque' = (y - torque) / tau.
    r = lead / pole
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0 / channel.inertia],
                  [0.0, 0.0, -1.0 / pole, 0.0],
                  [0.0, 0.0, (1.0 - r) / tau, -1.0 / tau]])
    B = np.array([0.0, 0.0, 1.0 / pole, r / tau])
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4] = A * h, B * h
    E = _expm(M)
    Ad, Bd = E[:4, :4], E[:4, 4]
    steps = act.delay_steps + extra_steps
    size = 4 + steps
    closed = np.zeros((size, size))
    closed[:4, :4] = Ad
    closed[:4, 4 + steps - 1] = Bd        # the oldest command is applied
    law = -np.array([channel.stiffness, channel.damping, 0.0, 0.0])
    closed[4, :4] = law                   # the newest command, from this tick's state
    for i in range(1, steps):
        closed[4 + i, 4 + i - 1] = 1.0    # the shift register
    return float(np.abs(np.linalg.eigvals(closed)).max())


@pytest.mark.parametrize("channel", [ATTITUDE, JOINT_2])
def test_the_margin_predicts_the_delay_at_which_the_sampled_loop_loses_stability(channel):
    """The exact discretisation of the paper's actuation (hold, one period, the lead and
    the 41 ms lag) with d further whole periods of delay: stable for the whole periods
    within the margin, unstable from the first beyond it (9.2 and 2.1 periods here)."""
    margin = delay_margin(channel, PAPER_ACTUATION)
    h = PAPER_ACTUATION.control_period
    edge = margin.delay_margin / h
    assert edge > 1.0  # (both channels keep a margin of more than a period)
    assert _sampled_loop_radius(channel, PAPER_ACTUATION, math.floor(edge)) < 1.0
    assert _sampled_loop_radius(channel, PAPER_ACTUATION, math.ceil(edge)) > 1.0


@pytest.mark.parametrize("channel", [ATTITUDE, JOINT_2])
def test_the_greatest_gain_factor_is_the_sampled_loops_edge(channel):
    """Both gains times c: the greatest c the margin keeps stable (6.57 and 2.43 here) is
    where the exact sampled loop's spectral radius crosses 1, to 2 %."""
    edge = greatest_stable(lambda c: delay_margin(scaled(channel, c), PAPER_ACTUATION).stable,
                           1e-3, 1e3)
    assert _sampled_loop_radius(scaled(channel, 0.98 * edge), PAPER_ACTUATION, 0) < 1.0
    assert _sampled_loop_radius(scaled(channel, 1.02 * edge), PAPER_ACTUATION, 0) > 1.0


@pytest.mark.parametrize("bandwidth_hz, w", [(30.0, 50.0), (300.0, 130.0), (1000.0, 700.0)])
def test_the_joint_filter_response_is_the_filters_steady_sinusoid(bandwidth_hz, w):
    """JointFilter's own steps on samples of sin(w t): the angle read at the next tick
    (carried on one period at the estimated rate) and the rate, fitted to a sinusoid
    after the transient, against H_e and i w H_r."""
    T = 1.0 / 1024.0
    joint = JointFilter(n=1, bandwidth_hz=bandwidth_hz, period=T)
    state = joint.initial_state(np.zeros(1), np.zeros(1))
    times = np.arange(6000) * T
    read_angle, read_rate = [], []
    for k, t in enumerate(times):
        read = joint.estimate(state, t)  # what the law reads at tick k (samples < k)
        read_angle.append(read[0][0])
        read_rate.append(read[1][0])
        state = joint.step(state, np.array([math.sin(w * t)]), t)
    late = times > 2000 * T
    basis = np.column_stack([np.sin(w * times[late]), np.cos(w * times[late])])

    def phasor(signal):  # a sin + b cos = Im((a + i b) e^{i w t})
        (a, b), *_ = np.linalg.lstsq(basis, np.asarray(signal)[late], rcond=None)
        return complex(a, b)
    h_e, h_r = joint_filter_response(*alpha_beta_gains(bandwidth_hz, T), T)(np.array([w]))
    assert phasor(read_angle) == pytest.approx(h_e[0], abs=1e-9)
    assert phasor(read_rate) == pytest.approx(1j * w * h_r[0], abs=1e-9 * w)


def test_plan_reports_the_paper_sensed_limits():
    """paper_sensed's margins from the scenario: joint 2 is the tightest channel and the
    estimate takes margin from every channel (its lags only add phase)."""
    margins = channel_margins(resolve(load_scenario(scenario_name="paper_sensed")))
    assert [m.name for m in margins] == ["attitude", "joint 1", "joint 2"]
    tightest = min(margins, key=lambda m: m.sensed.delay_margin)
    assert tightest.name == "joint 2"
    for margin in margins:
        assert 0.0 < margin.sensed.delay_margin < margin.truth.delay_margin
        assert margin.least_rate_hz < margin.rate_hz
        assert 1.0 < margin.gain_factor < margin.gain_factor_truth


def test_a_channel_without_a_margin_on_the_true_state_is_named_not_judged():
    """three_joint's light joint 3 (k_r 1, k_rdot 0.04): its linearised channel has no
    margin on the true state (the flown three_joint is shipped), so plan names it and
    judges the others."""
    from drake_aerial.experiments.sensing_margins import margin_lines
    resolved = resolve(load_scenario(scenario_name="three_joint", scenario_text=(
        "{sensors: {imu: {}, pose_sensor: {}, joint_encoders: {}, "
        "estimator: {joint_filter_bandwidth_hz: 1000.0}}}")))
    margins = {m.name: m for m in channel_margins(resolved)}
    assert not margins["joint 3"].truth.stable
    lines = margin_lines(resolved)
    assert len(lines) == 3 and "joint 3" not in lines[0] + lines[1]
    assert lines[2].startswith("  sensors: joint 3 without a margin on the true state")


def _attitude_band(series, t_from: float, frequency_hz: float) -> tuple[float, float]:
    """The EE attitude error's RMS in [0.7, 1.3] x frequency_hz (rad) after t_from, and
    the frequency of its largest spectral line (Hz)."""
    t, error = np.asarray(series["t"]), np.asarray(series["ee_attitude_error"])
    x = error[t >= t_from] - error[t >= t_from].mean()
    f = np.fft.rfftfreq(x.size, t[1] - t[0])
    power = np.abs(np.fft.rfft(x))**2
    band = (f > 0.7 * frequency_hz) & (f < 1.3 * frequency_hz)
    return math.sqrt(2.0 * power[band].sum()) / x.size, float(f[np.argmax(power[1:]) + 1])


def test_the_loop_loses_stability_where_the_margin_says_within_a_factor_2():
    """paper_sensed flown (4 s, logged at 1 kHz) with the joint filter at twice and at
    half the least bandwidth the margin predicts: at half, joint 2's channel oscillates
    at the predicted crossover frequency (its largest line within 15 %) at more than 10
    times the amplitude at twice, where the loop keeps its margin (measured: 35 times;
    docs/results.md, "Sensor quality")."""
    from drake_aerial.experiments.sweep import _simulate
    scenario = load_scenario(scenario_name="paper_sensed")
    joint_2 = channel_margins(resolve(scenario))[2]
    edge = joint_2.least_rate_hz
    crossover_hz = joint_2.sensed.crossover / (2.0 * math.pi)
    bands = {}
    for factor in (2.0, 0.5):
        run = load_scenario(scenario_name="paper_sensed", scenario_text=(
            "{duration: 4.0, metrics_window_start: 1.0, log_period: 0.0009765625, "
            f"sensors: {{estimator: {{joint_filter_bandwidth_hz: {factor * edge!r}}}}}}}"))
        _, series = _simulate(run)
        bands[factor] = _attitude_band(series, 1.0, crossover_hz)
    (stable, _), (unstable, line) = bands[2.0], bands[0.5]
    assert line == pytest.approx(crossover_hz, rel=0.15)
    assert unstable > 10.0 * stable
