# Shipped Monte Carlo sweeps for `drake-aerial sweep --samples N --sweep_name NAME`.
# Each top-level key is a sweep; fields left out take the defaults of
# drake_aerial.experiments.sampling.Sweep. Angles in rad, lengths in m.

# Disturbance seeds x controller-model inertia factors (in the scenario's range) x the
# initial state perturbed by up to 5 cm per axis and 3 deg per angle (base attitude and
# joints) about the scenario's start.
perturbed:
  seed: 0
  base_position: 0.05
  base_rpy: 0.05235987755982988
  joints: 0.05235987755982988

# The disturbance and model error only (the scenario's own start).
seeds_and_factors: {}

# As `perturbed`, and the attitude gain k_xi on a grid (samples cycle through it) and the
# joint gains k_r drawn in a range.
gains:
  base_position: 0.05
  base_rpy: 0.05235987755982988
  joints: 0.05235987755982988
  gains:
    - {name: k_xi, values: [12.0, 20.0, 28.0]}
    - {name: k_r, low: 1.5, high: 2.5}

# The environment unknown to the controller: every wall of the scenario's environment
# moved by up to 2 cm along its normal and its stiffness scaled by 0.5 to 1.5, with the
# disturbance seeds and model-error factors (a scenario with walls: --scenario_text).
walls_perturbed:
  wall_offset: 0.02
  wall_stiffness: 0.5

# Sensor quality, one factor at a time about the scenario's sensors (a scenario with
# sensors: paper_sensed), on the scenario's own seed and model error: each factor pushed
# from its realistic value until the loop loses its stability, or to the end of the
# physically meaningful range (docs/results.md, "Sensor quality"); sample_0000 is the
# scenario itself. 36 samples.
sensing:
  disturbance_seeds: false
  inertia_factors: false
  sensor_design: one_at_a_time
  sensors:
    - {name: pose_sensor.latency_periods, values: [1, 8, 15, 30]}
    - {name: pose_sensor.rate_hz, values: [30.0, 10.0, 5.0, 2.0, 1.0]}
    - {name: pose_sensor.position_noise_m, scale: true, values: [10.0, 100.0]}
    - {name: pose_sensor.attitude_noise_rad, scale: true, values: [10.0, 100.0]}
    - {name: imu.rate_hz, values: [500.0, 250.0, 125.0]}
    - {name: imu.gyro_noise_density, scale: true, values: [100.0, 1000.0, 3000.0]}
    - {name: imu.accel_noise_density, scale: true, values: [100.0, 1000.0, 3000.0]}
    - {name: joint_encoders.bits, values: [10, 8, 6, 5, 4]}
    - {name: estimator.joint_filter_bandwidth_hz,
       values: [500.0, 300.0, 250.0, 200.0, 150.0, 100.0, 70.0, 50.0, 30.0]}

# The IMU's rate below the motion capture's 120 Hz: the motion capture at 20 Hz (each
# pose sample falls between two IMU samples) and the IMU from its 1 kHz down past the
# rate `plan` says the attitude gains need (docs/results.md, "Sensor quality"). 7 samples.
sensing_imu_rate:
  disturbance_seeds: false
  inertia_factors: false
  sensors:
    - {name: pose_sensor.rate_hz, values: [20.0]}
    - {name: imu.rate_hz, values: [1000.0, 208.0, 104.0, 78.0, 52.0, 39.0, 26.0]}
