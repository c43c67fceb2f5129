"""The state estimator against what it did not compute: a closed-form motion's truth and
its derivatives (tests/sensing_motion.py), the discretization error of its propagation
derived here, the chi-square distribution of a consistent filter's NEES, the filter that
receives the same measurements on time, and the closed-form lag of its joint filter."""

import math

import numpy as np

from drake_aerial.math.so3 import exp_so3, log_so3, quaternion_wxyz, rotation_from_quaternion
from drake_aerial.sensing import eskf
from drake_aerial.sensing.base_filter import BaseFilter
from drake_aerial.sensing.config import (
    EstimatorConfig, ImuConfig, PoseSensorConfig)
from drake_aerial.sensing.joint_filter import JointFilter, alpha_beta_gains, steady_lag
from drake_aerial.sensing.layouts import ERROR, INNOVATION, NOMINAL
from drake_aerial.sensing.sensor_models import ImuModel, PoseModel
from drake_aerial.systems.state_estimator import StateEstimator
from sensing_diagram import exact_pose, ideal_imu, run_diagram
from sensing_loop import Setup, covariance_of, nominal_of, run
from sensing_motion import N, PaperLikeMotion, chi2_interval

MOTION = PaperLikeMotion()
RATES = (250.0, 500.0, 1000.0)
DURATION = 10.0


def _initial_joints():
    return MOTION.joints(0.0)


def _errors(times, positions, velocities, quaternions):
    """|p - p_hat|, |v - v_hat|, |log(R_hat^T R)| against the motion at each time."""
    position = [np.linalg.norm(p - MOTION.position(t)) for t, p in zip(times, positions)]
    velocity = [np.linalg.norm(v - MOTION.velocity(t)) for t, v in zip(times, velocities)]
    attitude = [np.linalg.norm(log_so3(rotation_from_quaternion(q).T @ MOTION.rotation(t)))
                for t, q in zip(times, quaternions)]
    return np.array(position), np.array(velocity), np.array(attitude)


def discretization_bound(h: float, times) -> tuple:
    """Leading-order bounds (E_p, E_v, E_theta) at ``times`` of the error of the
    propagation alone (exact samples, no corrections) at IMU period h.

    Over [t_k, t_k + h] the filter integrates the line through the samples at t_k - h
    and t_k at its midpoint. The line misses the input there by (3/8) h^2 u'' (the error
    of linear extrapolation from nodes -h, 0 to h/2 is u''/2 (h/2)(3h/2)), and the
    midpoint rule misses the integral of the exact input by h^3 u''/24. So:

    - attitude: R' = R exp(h w_mid) against the exact exp(int w + coning): the rotation
      vector is off by h^3 (3/8 - 1/24) w'' = h^3 w''/3 plus the coning term of
      Magnus' expansion, h^3 |w x w_dot| / 12; a rotation error is carried without growth
      by the exact kinematics (it only turns), so E_theta sums the local errors;
    - velocity: h R_mid f_mid against int R f: the midpoint rule's h^3 |p''''| / 24 (R f =
      p_ddot - g), R_mid = R exp(h w_mid / 2) off by h^2 |w_dot| / 8 from R at the
      midpoint (int_0^{h/2} w = h w_mid/2 - h^2 w_dot/8), times |f| h, and f_mid off by
      (3/8) h^2 f'' times h; and an attitude error turns the specific force: E_v grows at
      |f| E_theta;
    - position: p' = p + v h + a_mid h^2/2 against p + v h + int (h - s) a: off by
      h^3 |p'''| / 12 per step; E_p grows at E_v.

    The first interval has one sample only (held: no line): off by h^2 |w_dot(0)|/2 in
    attitude and h^2 |f_dot(0)|/2 in velocity. Dividing each local error by h gives a
    rate, so that with h^2 factored out:

        E_theta(t) = h^2 [|w_dot(0)|/2 + int_0^t (|w''|/3 + |w x w_dot|/12)]
        E_v(t) = h^2 [|f_dot(0)|/2 + int_0^t (|p''''|/24 + |f||w_dot|/8 + 3|f''|/8)]
                 + int_0^t |f| E_theta
        E_p(t) = h^2 int_0^t |p'''|/12 + int_0^t E_v

    The norms come from the motion's jets (exact derivatives) on a 5 ms grid; the terms
    dropped are O(h^3) (relative h times the motion's frequencies: about 2 % at 250 Hz).
    Each step's errors are added by the triangle inequality, so the bound is not tight:
    the test's sharp check is the order."""
    grid = np.linspace(0.0, DURATION, 2001)
    rows = []
    for t in grid:
        p, _, w, f = MOTION.jets(t, 5)
        P, W, F = p.derivatives(), w.derivatives(), f.derivatives()
        norm = np.linalg.norm
        rows.append([norm(W[2]) / 3 + norm(np.cross(W[0], W[1])) / 12,
                     norm(P[4]) / 24 + norm(F[0]) * norm(W[1]) / 8 + 3 * norm(F[2]) / 8,
                     norm(P[3]) / 12, norm(F[0]), norm(W[1]), norm(F[1])])
    rows = np.array(rows)

    def integral(values):
        steps = 0.5 * (values[1:] + values[:-1]) * np.diff(grid)
        return np.concatenate([[0.0], np.cumsum(steps)])

    h2 = h * h
    E_theta = h2 * (rows[0, 4] / 2 + integral(rows[:, 0]))
    E_v = h2 * (rows[0, 5] / 2 + integral(rows[:, 1])) + integral(rows[:, 3] * E_theta)
    E_p = h2 * integral(rows[:, 2]) + integral(E_v)
    return tuple(np.interp(times, grid, bound) for bound in (E_p, E_v, E_theta))


def _observed_orders(maxima: dict) -> list:
    """log2 of the ratio of the largest errors at successive rates (each twice the last),
    per quantity."""
    return [np.log2(np.array(maxima[slow]) / np.array(maxima[fast]))
            for slow, fast in zip(RATES, RATES[1:])]


def test_the_estimators_ports_and_state():
    config = EstimatorConfig()
    system = StateEstimator(n=N, imu=ImuConfig(), pose_sensor=PoseSensorConfig(),
                            encoder_period=1.0 / 1024.0, config=config,
                            initial_state=MOTION.state(0.0), gravity=9.81)
    inputs = [system.get_input_port(i) for i in range(system.num_input_ports())]
    outputs = [system.get_output_port(i) for i in range(system.num_output_ports())]
    assert [(p.get_name(), p.size()) for p in inputs] == [
        ("imu_sample", 7), ("pose_measurement", 9), ("encoder_sample", N + 1)]
    assert [(p.get_name(), p.size()) for p in outputs] == [
        ("estimated_state", 7 + N + 6 + N), ("innovation", INNOVATION.size),
        ("covariance_diagonal", ERROR.size)]
    # The buffer reaches back over one pose period of latency and an IMU tick, plus one.
    assert system.base.entries == math.floor(1000.0 / 120.0) + 3
    context = system.CreateDefaultContext()
    assert context.num_discrete_state_groups() == 3
    # Without a pose sensor: no port, and a buffer of the current tick only.
    dead_reckoning = StateEstimator(n=N, imu=ImuConfig(), pose_sensor=None,
                                    encoder_period=1.0 / 1024.0, config=config,
                                    initial_state=MOTION.state(0.0), gravity=9.81)
    assert not dead_reckoning.HasInputPort("pose_measurement")
    assert dead_reckoning.base.entries == 1


def test_dead_reckoning_is_within_its_discretization_bound_and_second_order():
    """Acceptance (b), the propagation: exact IMU samples, exact initial state and biases,
    no pose measurements: the Drake estimator's error over 10 s stays under
    ``discretization_bound`` at every IMU tick, at 250, 500 and 1000 Hz, and the largest
    errors fall by 4 per halving of the period (the observed order rounds to 2)."""
    maxima = {}
    for rate in RATES:
        setup = Setup(imu_sensor=ideal_imu(rate), imu_filter=ImuConfig(rate_hz=rate),
                      pose_sensor=None)
        logs = run_diagram(setup, DURATION)
        times, x = logs.estimated_state
        errors = _errors(times, x[4:7].T, x[7 + N + 3:7 + N + 6].T, x[:4].T)
        bounds = discretization_bound(1.0 / rate, times)
        for error, bound in zip(errors, bounds):
            assert np.all(error <= bound), (rate, np.max(error / np.maximum(bound, 1e-300)))
        maxima[rate] = [error.max() for error in errors]
    print("\ndead reckoning, largest |p|, |v|, |theta| errors over 10 s:", maxima)
    for orders in _observed_orders(maxima):
        assert np.all(np.round(orders) == 2), orders


def test_with_exact_pose_measurements_the_estimate_is_second_order():
    """Acceptance (b) with the corrections: exact IMU samples and exact motion capture at
    120 Hz one period late, fused by the filter of the realistic noise model: the largest
    error over 10 s still falls by 4 per halving of the IMU period (it is the filter's
    linear response to the O(h^2) propagation error), and at 1 kHz it is within the
    issue's 1e-4 m and 1e-4 rad. (The pure steps of tests/sensing_loop.py, equal to the
    Drake diagram's to the bit: test_the_drake_estimator_is_the_pure_filter_to_the_bit.)"""
    maxima = {}
    for rate in RATES:
        setup = Setup(imu_sensor=ideal_imu(rate), imu_filter=ImuConfig(rate_hz=rate),
                      pose_sensor=exact_pose(PoseSensorConfig()),
                      pose_filter=PoseSensorConfig())
        log = run(MOTION, setup, DURATION, MOTION.nominal(0.0), _initial_joints())
        nominal = np.array([nominal_of(entry) for entry in log.entries])
        errors = _errors(log.times, nominal[:, NOMINAL.slice("p_WB")],
                         nominal[:, NOMINAL.slice("v_WB_W")],
                         nominal[:, NOMINAL.slice("quaternion_WB")])
        maxima[rate] = [error.max() for error in errors]
    print("\nexact pose at 120 Hz, largest |p|, |v|, |theta| errors over 10 s:", maxima)
    for orders in _observed_orders(maxima):
        assert np.all(np.round(orders) == 2), orders
    position, _, attitude = maxima[1000.0]
    assert position <= 1e-4 and attitude <= 1e-4


def test_the_drake_estimator_is_the_pure_filter_to_the_bit():
    """The Drake diagram (ImuSampler, PoseSensor, JointEncoders, StateEstimator) and the
    pure steps of tests/sensing_loop.py, with realistic noise, one period of latency and
    20 % dropouts: every logged output equal to the bit over 1 s (so the Monte Carlo runs
    below, on the pure steps, are runs of the Drake systems)."""
    setup = Setup(pose_sensor=PoseSensorConfig(dropout_probability=0.2), seed=3)
    logs = run_diagram(setup, 1.0)
    log = run(MOTION, setup, 1.0, MOTION.nominal(0.0), _initial_joints())
    times, x = logs.estimated_state
    np.testing.assert_array_equal(times, log.times)
    predicted = np.array(log.predicted)
    joints = np.array([np.concatenate(pair) for pair in log.predicted_joints])
    expected = np.hstack([predicted[:, NOMINAL.slice("quaternion_WB")],
                          predicted[:, NOMINAL.slice("p_WB")], joints[:, :N],
                          np.array(log.predicted_w_WB_W), predicted[:, NOMINAL.slice("v_WB_W")],
                          joints[:, N:]])
    np.testing.assert_array_equal(x.T, expected)
    np.testing.assert_array_equal(logs.covariance_diagonal[1].T, log.covariance_diagonal)
    # Every innovation the loop made, in order, is one the diagram held (the log's
    # distinct rows after the first zero ones).
    held = logs.innovation[1].T
    distinct = [row for i, row in enumerate(held) if i == 0 or not np.array_equal(row, held[i - 1])]
    np.testing.assert_array_equal(np.array(distinct[1:]), np.array(log.innovations))
    # One per valid measurement released (the lost ones are not fused), and some lost.
    released = logs.pose_measurement[1].T
    valid = released[(released[:, -1] > -math.inf) & (released[:, -2] == 1.0)]
    assert len(np.unique(valid[:, -1])) == len(log.innovations) < len(released) - 1


def _imu_and_pose_streams(duration, h, pose: PoseSensorConfig, seed):
    """The IMU samples at t_k = k h and the pose samples at t_j = j / rate_hz, with noise."""
    imu = ImuModel(config=ImuConfig(rate_hz=1.0 / h), seed=seed)
    walks = imu.initial_walks()
    samples = []
    for k in range(int(round(duration / h)) + 1):
        t = k * h
        sample, walks = imu.sample(walks, MOTION.w_WB_B(t), MOTION.specific_force_B(t), t)
        samples.append(sample)
    model = PoseModel(config=pose, seed=seed)
    measurements = [model.measure(j, MOTION.position(j * pose.period),
                                  MOTION.rotation(j * pose.period), j * pose.period)
                    for j in range(int(duration * pose.rate_hz) + 1)]
    return samples, measurements


def test_a_late_measurement_is_fused_as_if_it_had_come_on_time():
    """The filter with motion capture two periods late equals, to the bit, the filter that
    had every measurement at the first IMU tick after its capture, forked right after
    fusing the same measurement and carried on without another: the buffer and the
    propagation again from the capture time are the filter on time, read late."""
    h, seed = 1.0 / 1000.0, 5
    late = PoseSensorConfig(latency_periods=2)
    samples, measurements = _imu_and_pose_streams(1.0, h, late, seed)
    filters = {"late": BaseFilter(imu=ImuConfig(), pose=late, config=EstimatorConfig(),
                                  gravity=9.81),
               "on_time": BaseFilter(imu=ImuConfig(), pose=PoseSensorConfig(),
                                     config=EstimatorConfig(), gravity=9.81)}
    delays = {"late": late.latency, "on_time": 0.0}
    states = {name: f.initial_state(MOTION.nominal(0.0)) for name, f in filters.items()}
    fused_at = {"late": {}, "on_time": {}}     # measurement j -> (tick, state after it)
    for k in range(1, len(samples)):
        t = k * h
        for name, f in filters.items():
            # The newest measurement released strictly before t (Drake's order).
            released = [m for m in measurements if m[-1] + delays[name] < t - 1e-12]
            pose = released[-1] if released else None
            states[name], innovation = f.tick(states[name], samples[k - 1], pose, t)
            if innovation is not None:
                j = int(round(innovation[-1] * late.rate_hz))
                fused_at[name][j] = (k, states[name].copy())
    compared = 0
    on_time = filters["on_time"]
    for j, (k_late, late_state) in fused_at["late"].items():
        k, fork = fused_at["on_time"][j]
        for i in range(k + 1, k_late + 1):
            fork, _ = on_time.tick(fork, samples[i - 1], None, i * h)
        np.testing.assert_array_equal(filters["late"].current(late_state), on_time.current(fork))
        compared += 1
    assert compared >= 115


def test_a_measurement_older_than_the_buffer_is_counted_and_left_out():
    f = BaseFilter(imu=ImuConfig(), pose=PoseSensorConfig(), config=EstimatorConfig(),
                   gravity=9.81)
    samples, measurements = _imu_and_pose_streams(0.05, 1e-3, PoseSensorConfig(), 0)
    state = f.initial_state(MOTION.nominal(0.0))
    for k in range(1, 51):
        state, _ = f.tick(state, samples[k - 1], None, k * 1e-3)
    before = state.copy()
    state, innovation = f.tick(state, samples[50], measurements[1], 0.051)   # t_m = 8.3 ms
    assert innovation is None and f.layout.block(state, "too_old") == 1.0
    after, _ = f.tick(before, samples[50], None, 0.051)
    np.testing.assert_array_equal(f.layout.block(state, "entries"),
                                  f.layout.block(after, "entries"))


def _perturbed(nominal, rng, covariance):
    """An estimate whose error truth - estimate is drawn from N(0, covariance)."""
    error = rng.multivariate_normal(np.zeros(ERROR.size), covariance)
    estimate = np.array(nominal)
    estimate[NOMINAL.slice("p_WB")] -= error[ERROR.slice("p_WB")]
    estimate[NOMINAL.slice("v_WB_W")] -= error[ERROR.slice("v_WB_W")]
    R = rotation_from_quaternion(nominal[NOMINAL.slice("quaternion_WB")])
    estimate[NOMINAL.slice("quaternion_WB")] = quaternion_wxyz(
        R @ exp_so3(-error[ERROR.slice("theta_B")]))
    estimate[NOMINAL.slice("gyro_bias")] -= error[ERROR.slice("gyro_bias")]
    estimate[NOMINAL.slice("accel_bias")] -= error[ERROR.slice("accel_bias")]
    return estimate


def test_the_nees_over_10_s_is_consistent():
    """Acceptance (b), consistency: the realistic sensors (the defaults: a 1 kHz IMU with
    its noise and bias walks, motion capture at 120 Hz one period late) on M seeded runs
    of 10 s, each with constant IMU biases drawn from the filter's initial bias spread and
    an initial estimate whose error is drawn from its initial covariance. At each second
    the NEES e^T P^-1 e of the 15-dimensional error is chi-square(15) if the filter is
    consistent, and the M runs are independent: their mean is chi-square(15 M) / M. The
    mean over the 10 times and the M runs has the same mean and a variance no larger (an
    average of equally distributed, correlated variables), so it lies in the central 95 %
    interval of chi-square(15 M) / M at least 95 % of the time: the test."""
    runs, dimension = 10, ERROR.size
    config = EstimatorConfig()
    nees = np.zeros((runs, 10))
    for seed in range(runs):
        rng = np.random.default_rng([seed, 29])
        bias = rng.normal(0.0, np.repeat([config.initial_gyro_bias_std,
                                          config.initial_accel_bias_std], 3))
        setup = Setup(imu_sensor=ImuConfig(gyro_constant_bias=bias[:3].tolist(),
                                           accel_constant_bias=bias[3:].tolist()),
                      imu_filter=ImuConfig(), seed=seed)
        base = BaseFilter(imu=ImuConfig(), pose=None, config=config, gravity=9.81)
        start = _perturbed(MOTION.nominal(0.0, bias), rng, base.initial_covariance())
        log = run(MOTION, setup, DURATION, start, _initial_joints(), log_every=1000)
        for i, (entry, truth) in enumerate(zip(log.entries[1:], log.truth[1:])):
            error = eskf.error_state(truth, nominal_of(entry))
            nees[seed, i] = error @ np.linalg.solve(covariance_of(entry), error)
    low, high = chi2_interval(dimension * runs)
    print(f"\nNEES mean {nees.mean():.2f} (95 % interval [{low / runs:.2f}, "
          f"{high / runs:.2f}] for {runs} runs of dimension {dimension}); per second:",
          np.round(nees.mean(axis=0), 2))
    assert low / runs <= nees.mean() <= high / runs


def test_the_joint_filters_lag_is_its_closed_form():
    """The alpha-beta filter at the control rate against its closed forms (the module's
    docstring): a constant rate followed without error, a constant acceleration a with
    steady errors (1 - alpha) a T^2 / beta in angle, (alpha - beta/2) a T / beta in rate
    and a T^2 / beta one period on; 2000 samples make the transient rho^k negligible, and
    the tolerance is round-off of angles of about 2 rad over 2000 steps."""
    T = 1.0 / 1024.0
    joints = JointFilter(n=1, bandwidth_hz=30.0, period=T)
    alpha, beta = alpha_beta_gains(30.0, T)
    lag = steady_lag(alpha, beta, T)
    for rate, acceleration in ((0.7, 0.0), (0.0, 1.3)):
        state = joints.initial_state([0.0], [0.0])
        for k in range(2000):
            t = k * T
            state = joints.step(state, [rate * t + 0.5 * acceleration * t * t], t)
        t = 1999 * T
        r, rdot = joints.estimate(state, t)
        angle, speed = rate * t + 0.5 * acceleration * t * t, rate + acceleration * t
        np.testing.assert_allclose(angle - r[0], lag["angle"] * acceleration, atol=1e-12)
        np.testing.assert_allclose(speed - rdot[0], lag["rate"] * acceleration, atol=1e-9)
        ahead, _ = joints.estimate(state, t + T)
        np.testing.assert_allclose(rate * (t + T) + 0.5 * acceleration * (t + T) ** 2 - ahead[0],
                                   lag["predicted_angle"] * acceleration, atol=1e-12)
    # The continuous limits of the docstring: 1 / omega^2 and 2 / omega.
    omega = 2.0 * math.pi * 30.0
    small = steady_lag(*alpha_beta_gains(30.0, 1e-7), 1e-7)
    assert math.isclose(small["angle"], 1.0 / omega ** 2, rel_tol=1e-4)
    assert math.isclose(small["rate"], 2.0 / omega, rel_tol=1e-4)
    print(f"\njoint rate lag at 1024 Hz, 30 Hz: {lag['rate'] * 1e3:.2f} ms (2/omega = "
          f"{2e3 / omega:.2f} ms)")
