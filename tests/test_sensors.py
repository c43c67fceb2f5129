"""The sensors (systems.imu, systems.pose_sensor, systems.joint_encoders) against their
configured models: noise against its density by the chi-square distribution of sample
variances, the bias walk by its increments, dropouts by the binomial distribution, the
latency and the quantization exactly, the IMU's readings against MultibodyPlant's
kinematics; and their configurations from YAML."""

import math
from dataclasses import replace

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from drake_aerial.math.so3 import log_so3, rotation_from_quaternion
from drake_aerial.model import sdf
from drake_aerial.model.parameters import paper_parameters
from drake_aerial.model.plant import StateLayout, add_plant_with_scene_graph
from drake_aerial.sensing.base_filter import BaseFilter
from drake_aerial.sensing.config import (
    EstimatorConfig, ImuConfig, JointEncoderConfig, PoseSensorConfig, SensorsConfig)
from drake_aerial.sensing.layouts import IMU_SAMPLE, POSE_MEASUREMENT
from drake_aerial.sensing.noise import SampleDraws
from drake_aerial.systems.imu import Imu, ImuSampler
from drake_aerial.systems.joint_encoders import JointEncoders
from drake_aerial.systems.pose_sensor import PoseSensor
from drake_aerial.validation import BadInputError, check_fields
from sensing_diagram import run_diagram
from sensing_loop import Setup
from sensing_motion import N, MotionSource, binomial_interval, chi2_interval, chi2_quantile

W_TRUE = np.array([0.3, -0.2, 0.1])
F_TRUE = np.array([0.5, -1.0, 9.81])


# ----- configurations ---------------------------------------------------------------------
def test_the_configs_load_from_yaml_and_absent_is_off():
    text = "imu: {rate_hz: 500.0}\npose_sensor: {latency_periods: 2}\njoint_encoders: {}\n"
    config = yaml_load_typed(schema=SensorsConfig, data=text, defaults=SensorsConfig())
    assert config.imu == replace(ImuConfig(), rate_hz=500.0)
    assert config.pose_sensor == replace(PoseSensorConfig(), latency_periods=2)
    assert config.joint_encoders == JointEncoderConfig() and config.estimator is None
    assert config.enabled and not SensorsConfig().enabled
    check_fields(config, "sensors.")
    config.validate()
    # The documented defaults, in the datasheets' units.
    imu = ImuConfig()
    assert math.isclose(math.degrees(imu.gyro_noise_density), 0.014)
    assert math.isclose(imu.accel_noise_density / 9.80665, 175e-6)
    assert math.isclose(math.degrees(imu.gyro_range), 2000.0)
    pose = PoseSensorConfig()
    assert (pose.rate_hz, pose.position_noise_m) == (120.0, 1e-3)
    assert math.isclose(math.degrees(pose.attitude_noise_rad), 0.2)
    assert math.isclose(pose.latency, 1.0 / 120.0)
    assert JointEncoderConfig().resolution == 2.0 * math.pi / 2 ** 14


@pytest.mark.parametrize("config, field", [
    (SensorsConfig(imu=ImuConfig(rate_hz=0.0)), "sensors.imu.rate_hz"),
    (SensorsConfig(imu=ImuConfig(gyro_noise_density=-1.0)), "sensors.imu.gyro_noise_density"),
    (SensorsConfig(imu=ImuConfig(accel_constant_bias=[0.0, 0.0])),
     "sensors.imu.accel_constant_bias"),
    (SensorsConfig(pose_sensor=PoseSensorConfig(latency_periods=-1)),
     "sensors.pose_sensor.latency_periods"),
    (SensorsConfig(pose_sensor=PoseSensorConfig(dropout_probability=1.0)),
     "sensors.pose_sensor.dropout_probability"),
    (SensorsConfig(joint_encoders=JointEncoderConfig(bits=0)), "sensors.joint_encoders.bits"),
    (SensorsConfig(estimator=EstimatorConfig()), "sensors.estimator needs sensors.imu"),
    (SensorsConfig(imu=ImuConfig(rate_hz=100.0), pose_sensor=PoseSensorConfig(),
                   estimator=EstimatorConfig()), "sensors.pose_sensor.rate_hz"),
])
def test_bad_sensor_fields_are_one_line_errors_naming_the_field(config, field):
    with pytest.raises(BadInputError, match=field.replace(".", r"\.")) as error:
        config.validate()
    assert "\n" not in str(error.value)


def test_the_filter_refuses_a_noiseless_model():
    with pytest.raises(ValueError, match="noiseless model is singular"):
        BaseFilter(imu=replace(ImuConfig(), gyro_noise_density=0.0), pose=None,
                   config=EstimatorConfig(), gravity=9.81)


# ----- the IMU ------------------------------------------------------------------------------
def _imu_samples(config: ImuConfig, seconds: float, w=W_TRUE, f=F_TRUE, seed=0):
    """ImuSampler on constant truth: its samples (one row each) from t = 0."""
    builder = DiagramBuilder()
    imu = builder.AddNamedSystem("imu", ImuSampler(config=config, seed=seed))
    for name, value in (("w_WB_B", w), ("specific_force_B", f)):
        source = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(source.get_output_port(), imu.GetInputPort(name))
    logger = LogVectorOutput(imu.GetOutputPort("imu_sample"), builder, config.period)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(seconds)
    data = logger.FindLog(simulator.get_context()).data().T
    return data[1:]       # the logger reads before each tick: row 0 is the empty sample


def _variance_ratio_interval(dof: int):
    low, high = chi2_interval(dof)
    return low / dof, high / dof


def test_the_imus_white_noise_has_its_configured_density():
    """Bias walks off, constant biases on: each axis' samples are truth + constant bias +
    white noise of sigma = density sqrt(rate). With the mean known, sum (y - mu)^2 / sigma^2
    over the 3 axes and M samples is chi-square(3 M): its ratio to 3 M is in the central
    95 % interval; and M |mean - mu|^2 / sigma^2 summed over the axes (chi-square(3)) is
    below its 95 % quantile."""
    config = ImuConfig(gyro_bias_random_walk=0.0, accel_bias_random_walk=0.0,
                       gyro_constant_bias=[0.01, -0.02, 0.005],
                       accel_constant_bias=[0.1, 0.0, -0.05])
    samples = _imu_samples(config, 20.0)
    M = len(samples)
    checks = {"gyro": (IMU_SAMPLE.slice("w_WB_B"), W_TRUE + config.gyro_constant_bias,
                       config.gyro_noise_density),
              "accel": (IMU_SAMPLE.slice("specific_force_B"),
                        F_TRUE + config.accel_constant_bias, config.accel_noise_density)}
    low, high = _variance_ratio_interval(3 * M)
    for name, (columns, mean, density) in checks.items():
        sigma = density * math.sqrt(config.rate_hz)
        residual = samples[:, columns] - mean
        ratio = float(np.sum(residual ** 2)) / (3 * M * sigma ** 2)
        print(f"\n{name}: sample variance / density^2 rate = {ratio:.4f} "
              f"(95 % interval [{low:.4f}, {high:.4f}], {M} samples)")
        assert low <= ratio <= high
        assert M * float(np.sum(residual.mean(axis=0) ** 2)) / sigma ** 2 \
            <= chi2_quantile(0.95, 3)


def test_the_imus_bias_walk_has_its_configured_density():
    """White noise off: y_{k+1} - y_k = b_{k+1} - b_k, walk sqrt(h) times a standard normal
    each: sum of the squared increments / (walk^2 h) over 3 axes and M - 1 steps is
    chi-square(3 (M - 1))."""
    config = ImuConfig(gyro_noise_density=0.0, accel_noise_density=0.0)
    samples = _imu_samples(config, 20.0)
    h = config.period
    for columns, walk in ((IMU_SAMPLE.slice("w_WB_B"), config.gyro_bias_random_walk),
                          (IMU_SAMPLE.slice("specific_force_B"),
                           config.accel_bias_random_walk)):
        steps = np.diff(samples[:, columns], axis=0)
        dof = steps.size
        ratio = float(np.sum(steps ** 2)) / (dof * walk ** 2 * h)
        low, high = _variance_ratio_interval(dof)
        print(f"\nbias walk: increment variance / walk^2 h = {ratio:.4f} "
              f"(95 % interval [{low:.4f}, {high:.4f}])")
        assert low <= ratio <= high


def test_the_imu_saturates_at_its_ranges():
    config = replace(ImuConfig(), gyro_noise_density=0.0, accel_noise_density=0.0,
                     gyro_bias_random_walk=0.0, accel_bias_random_walk=0.0)
    w, f = np.array([50.0, -50.0, 1.0]), np.array([200.0, -300.0, 2.0])
    sample = _imu_samples(config, 0.0021, w=w, f=f)[-1]
    np.testing.assert_array_equal(IMU_SAMPLE.block(sample, "w_WB_B"),
                                  [config.gyro_range, -config.gyro_range, 1.0])
    np.testing.assert_array_equal(IMU_SAMPLE.block(sample, "specific_force_B"),
                                  [config.accel_range, -config.accel_range, 2.0])


def test_the_imu_reads_the_plants_base_rate_and_specific_force():
    """Drake's Gyroscope and Accelerometer in Imu, on the paper's plant flying free (no
    input) from a spinning, moving state: each noiseless sample equals R_WB^T w_WB_W and
    R_WB^T (a_WBo_W - g) of MultibodyPlant's state and generalized accelerations at the
    sample's time (round-off of two computations of the same accelerations)."""
    builder = DiagramBuilder()
    plant, _ = add_plant_with_scene_graph(builder, paper_parameters())
    config = replace(ImuConfig(), gyro_noise_density=0.0, accel_noise_density=0.0,
                     gyro_bias_random_walk=0.0, accel_bias_random_walk=0.0)
    imu = Imu.AddToBuilder(builder=builder, plant=plant, body_name=sdf.BASE_BODY,
                           config=config, seed=0)
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(plant.num_actuators())))
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port())
    h = config.period
    samples = LogVectorOutput(imu.GetOutputPort("imu_sample"), builder, h)
    states = LogVectorOutput(plant.get_state_output_port(), builder, h)
    accelerations = LogVectorOutput(plant.get_generalized_acceleration_output_port(),
                                    builder, h)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    layout = StateLayout(2)
    x0 = np.concatenate([layout.make_q(np.eye(3), [1.0, 0.0, 0.0], [-0.5, 0.5]),
                         layout.make_v([0.4, -1.0, 0.7], [0.5, 0.2, -0.3], [2.0, -1.5])])
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(
        simulator.get_mutable_context()), x0)
    simulator.AdvanceTo(0.05)
    context = simulator.get_context()
    sample_log, state_log = samples.FindLog(context), states.FindLog(context)
    times = state_log.sample_times()
    g = np.array([0.0, 0.0, -9.81])
    checked = 0
    for sample in sample_log.data().T:
        taken = sample[IMU_SAMPLE.offset("sample_time")]
        if taken == -math.inf:
            continue
        (i,) = np.flatnonzero(times == taken)
        x, vdot = state_log.data()[:, i], accelerations.FindLog(context).data()[:, i]
        R = layout.rotation(layout.q(x))
        v = layout.v(x)
        np.testing.assert_allclose(IMU_SAMPLE.block(sample, "w_WB_B"),
                                   R.T @ layout.velocities.block(v, "w_WB_W"), atol=1e-12)
        np.testing.assert_allclose(IMU_SAMPLE.block(sample, "specific_force_B"),
                                   R.T @ (layout.velocities.block(vdot, "v_WB_W") - g),
                                   atol=1e-10)
        checked += 1
    assert checked >= 49


# ----- motion capture ---------------------------------------------------------------------
def _pose_log(config: PoseSensorConfig, seconds: float, seed=0):
    logs = run_diagram(Setup(pose_sensor=config, seed=seed), seconds, estimator=False)
    measurements = logs.pose_measurement[1].T
    return measurements[np.isfinite(measurements[:, -1])]   # released ones


def test_motion_captures_noise_has_its_configured_deviations():
    """Against the motion at each capture time: p_m - p and log(R^T R_m) are 3-vectors of
    independent N(0, sigma^2) entries, so their summed squares over M samples, / sigma^2,
    are chi-square(3 M)."""
    config = PoseSensorConfig()
    measurements = _pose_log(config, 20.0)
    motion = MotionSource().motion
    position, attitude = [], []
    for row in measurements:
        t = row[POSE_MEASUREMENT.offset("capture_time")]
        position.append(POSE_MEASUREMENT.block(row, "p_WB") - motion.position(t))
        R_m = rotation_from_quaternion(POSE_MEASUREMENT.block(row, "quaternion_WB"))
        attitude.append(log_so3(motion.rotation(t).T @ R_m))
    dof = 3 * len(measurements)
    low, high = _variance_ratio_interval(dof)
    for residual, sigma in ((position, config.position_noise_m),
                            (attitude, config.attitude_noise_rad)):
        ratio = float(np.sum(np.square(residual))) / (dof * sigma ** 2)
        print(f"\npose noise: sample variance / sigma^2 = {ratio:.4f} "
              f"(95 % interval [{low:.4f}, {high:.4f}])")
        assert low <= ratio <= high


def test_motion_capture_drops_samples_at_its_configured_probability():
    config = PoseSensorConfig(dropout_probability=0.3)
    measurements = _pose_log(config, 20.0)
    lost = int(np.sum(measurements[:, POSE_MEASUREMENT.offset("valid")] == 0.0))
    low, high = binomial_interval(len(measurements), 0.3)
    print(f"\ndropouts: {lost} of {len(measurements)} (95 % interval [{low}, {high}])")
    assert low <= lost <= high


def test_motion_capture_is_late_by_exactly_its_latency():
    """Noise off, 3 periods late: over [t_j, t_{j+1}) the output is the pose at t_{j-3}
    with that capture time (to the bit: the same product j T as the sampler's tick),
    and not valid before the first release."""
    config = PoseSensorConfig(latency_periods=3, position_noise_m=0.0,
                              attitude_noise_rad=0.0)
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("motion", MotionSource())
    sensor = builder.AddNamedSystem("pose_sensor", PoseSensor(n=N, config=config, seed=0))
    builder.Connect(source.GetOutputPort("plant_state"), sensor.GetInputPort("plant_state"))
    simulator = Simulator(builder.Build())
    T = config.period
    for j in range(30):
        simulator.AdvanceTo((j + 0.5) * T)
        output = sensor.GetOutputPort("pose_measurement").Eval(
            sensor.GetMyContextFromRoot(simulator.get_context()))
        if j < 3:
            assert output[POSE_MEASUREMENT.offset("valid")] == 0.0
            continue
        captured = (j - 3) * T
        assert output[POSE_MEASUREMENT.offset("capture_time")] == captured
        assert output[POSE_MEASUREMENT.offset("valid")] == 1.0
        np.testing.assert_array_equal(POSE_MEASUREMENT.block(output, "p_WB"),
                                      source.motion.position(captured))
        R = rotation_from_quaternion(POSE_MEASUREMENT.block(output, "quaternion_WB"))
        np.testing.assert_allclose(R, source.motion.rotation(captured), atol=1e-15)


# ----- joint encoders -----------------------------------------------------------------------
def test_the_encoders_quantize_to_within_half_a_bit():
    """Each sample is a whole number of LSBs (2 pi / 2^bits) within half an LSB of the joint
    angle at its time (plus the round-off of one product, an ulp of the angle), and the
    error does reach beyond a quarter LSB (the angles are quantized, not passed)."""
    config = JointEncoderConfig(bits=10)
    period = 1.0 / 1024.0
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("motion", MotionSource())
    encoders = builder.AddNamedSystem("joint_encoders",
                                      JointEncoders(n=N, config=config, period=period))
    builder.Connect(source.GetOutputPort("plant_state"), encoders.GetInputPort("plant_state"))
    logger = LogVectorOutput(encoders.GetOutputPort("encoder_sample"), builder, period)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(2.0)
    samples = logger.FindLog(simulator.get_context()).data().T[1:]
    lsb = config.resolution
    errors = []
    for row in samples:
        r = source.motion.joints(row[-1])[0]
        errors.append(row[:N] - r)
        steps = row[:N] / lsb
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    errors = np.abs(np.array(errors))
    assert errors.max() <= 0.5 * lsb + np.spacing(4.0)
    assert errors.max() > 0.25 * lsb
    print(f"\nencoders: largest quantization error {errors.max() / lsb:.4f} LSB")


# ----- reproducibility ----------------------------------------------------------------------
def test_the_same_seed_gives_the_same_bits_and_another_seed_others():
    logs = [run_diagram(Setup(pose_sensor=PoseSensorConfig(dropout_probability=0.1),
                              seed=seed), 0.3) for seed in (7, 7, 8)]
    for name in ("imu_sample", "pose_measurement", "estimated_state", "covariance_diagonal",
                 "innovation"):
        first, again, other = (getattr(log, name)[1] for log in logs)
        np.testing.assert_array_equal(first, again)
        assert not np.array_equal(first, other), name
    # Each sensor its own stream of the seed.
    assert not np.array_equal(SampleDraws(seed=7, name="imu", normals=6).row(0),
                              SampleDraws(seed=7, name="pose_sensor", normals=6).row(0))


def test_the_intervals_are_the_tabulated_ones():
    """The tests' chi-square and binomial intervals against printed tables."""
    low, high = chi2_interval(10)
    assert (round(low, 3), round(high, 3)) == (3.247, 20.483)
    assert round(chi2_quantile(0.95, 3), 3) == 7.815
    assert binomial_interval(10, 0.5) == (2, 8)      # P(X <= 1) = P(X >= 9) = 0.0107
