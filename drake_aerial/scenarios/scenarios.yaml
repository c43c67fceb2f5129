# Shipped scenarios. Each top-level key is a scenario name for --scenario_name (a key
# starting with _ is a template, not a scenario); fields left out take the defaults of
# drake_aerial.scenario.Scenario: the paper's example (model, screw, perturbations) with
# the controller's defaults (drake_aerial/control/config.py), which are the printed laws
# with placeholder gains, NOT the paper example's gains below. A scenario that runs the
# paper's gains merges them (`controller: {<<: *paper_gains, ...}`) and overrides what
# it changes; `waypoints`, `paper_nominal`, `hybrid_demo` and `steep_waypoints` run the
# defaults. A part a scenario leaves out of the defaults is null (`disturbance: null`),
# a lag or a delay that is none is 0 (docs/user_guide.md, "Saying off").

# The gains of the paper's example (docs/results.md, "The paper's example"; chosen by
# measurement, docs/design.md §13), for the two-joint arm (a three-joint one overrides
# the joint channels).
_paper_gains: &paper_gains
  kp: [36.0, 36.0, 36.0]
  kv: [12.0, 12.0, 12.0]
  ki: [20.0, 20.0, 20.0]
  k_xi: 20.0
  k_omega: 3.0
  k_r: [2.0, 2.0]
  k_rdot: [0.12, 0.08]
  ki_r: [2.0, 2.0]
  acceleration_limit: 8.0
  desired_rate_limit: 10.0
  desired_acceleration_limit: 100.0
  # The lead cancels the 41 ms actuator lag and leaves a 10 ms one.
  lag_compensation_lead: 0.041
  lag_compensation_pole: 0.01

# The paper's numerical example (section IV; docs/design.md §3), in Drake's z-up frames,
# with everything on: 41 ms lag, 1.5 ms delay, random disturbances, 20 % model error,
# and the paper example's gains.
paper:
  controller:
    <<: *paper_gains

# The three-joint arm (joints 2 and 3 with non-parallel axes) on the paper's screw, with
# the paper's perturbations and the paper's gains but for the third, lighter joint channel
# (softer, less damped: seed 0 1.8 cm / 2.3 deg against 2.7 cm / 4.2 deg with the paper's
# k_r = 2 there). Stiffer joint gains (k_r = 3) lose the attitude under the lag.
three_joint:
  model: three_joint
  controller:
    <<: *paper_gains
    k_r: [2.0, 2.0, 1.0]
    k_rdot: [0.12, 0.08, 0.04]
    ki_r: [2.0]
  joint_references:
    - {value: 0.3, amplitude: 0.2, frequency: 0.25}
    - {value: -0.2}
  initial_joints: [-0.5, 0.3, -0.2]

# Timed end-effector waypoints joined by the C^4 rest-to-rest interpolation.
waypoints:
  trajectory: !WaypointTrajectory
    times: [0.0, 3.0, 6.0, 9.0]
    positions: [[1.3, 0.0, -0.1], [1.8, 0.5, 0.4], [1.2, 1.0, 0.6], [0.8, 0.2, 0.2]]
    rpy: [[0.0, 0.0, 0.0], [0.3, 0.2, 0.8], [0.0, -0.3, 1.6], [0.0, 0.0, 0.4]]
  duration: 10.0

# The paper's example with nothing but the law: no actuator lag or delay, no disturbance,
# an exact controller model, and the controllers running continuously. The law runs at
# every derivative evaluation here, so RK3 (4 per step) beats RK5 (7 per step) for both
# speed and accuracy; 3e-6 is the loosest accuracy whose 10 s metrics match the 1e-8
# reference (tests/test_accuracy.py; 1e-5 leaves 2.3e-8 m of integration error at 10 s).
paper_nominal:
  controller: {ki: [0.0, 0.0, 0.0], control_period: 0.0}
  actuators: {lag_time_constant: 0.0, delay: 0.0}
  disturbance: null
  uncertainty: null
  simulator_config: {integration_scheme: runge_kutta3, use_error_control: true,
                     max_step_size: 0.01, accuracy: 3.0e-6}

# Exercises the hybrid jump: hovering with the end effector level, the base starts
# pitched by 3.0 rad about joint 1's axis (|xi_e| near pi; about z1, so far from Lemma 1's
# singularity) and spinning outward at 14 rad/s: |xi_e| reaches pi + delta, the branch
# jumps once, and the attitude converges the short way.
hybrid_demo:
  trajectory: !WaypointTrajectory
    times: [0.0, 10.0]
    positions: [[0.35, 0.0, 0.0], [0.35, 0.0, 0.0]]
    rpy: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
  initial_base_position: [0.0, 0.0, 0.0]
  initial_base_rpy: [0.0, 3.0, 0.0]
  initial_base_angular_velocity: [0.0, 14.0, 0.0]
  initial_joints: [-0.2, 0.2]
  actuators: {lag_time_constant: 0.0, delay: 0.0}
  disturbance: null
  uncertainty: null
  duration: 5.0
  metrics_window_start: 4.0
  # The witness isolates the jump to the accuracy of an error-controlled integrator
  # (4e-9 s from the RK3 1e-8 reference here; fixed-step RK3 is 1.1e-4 off on the final
  # attitude error).
  simulator_config: {integration_scheme: runge_kutta5, use_error_control: true,
                     max_step_size: 0.01, accuracy: 1.0e-6}

# `paper` with the compensation beyond the paper's law (its Remark 8; README "Beyond the
# paper's law"): momentum observers of the external force on the COM and on the shape
# system (base torque, joints), from the controller's model and a model of the actuator
# chain, fed forward into (39) and (27). They hold the model mass's gravity offset and
# the inertia errors' effect, so the slow conditional integrals are off.
paper_compensated:
  controller:
    <<: *paper_gains
    ki: [0.0, 0.0, 0.0]
    ki_r: [0.0, 0.0]
  compensation:
    force_observer: true
    torque_observer: true
    time_constant: 0.05

# A steep descent through waypoints, with the law alone (as paper_nominal): the plain
# rest-to-rest interpolation stops at every waypoint, so its 1.6 m segments of 1 s
# accelerate downward faster than gravity and the net force F_d - m g reverses (`plan`
# refuses it; README "Feasible trajectories"). `plan --optimize` finds a trajectory
# through the same waypoints within plan_limits, and writes a scenario `simulate` runs.
# The base starts on that reference (its plan's first row).
steep_waypoints:
  trajectory: !WaypointTrajectory
    times: [0.0, 1.5, 2.5, 3.5, 5.0]
    positions: [[1.35, 0.0, 0.0], [1.35, 0.0, -0.5], [1.35, 0.0, -2.1], [1.35, 0.0, -3.7],
                [1.35, 0.0, -4.2]]
    rpy: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.2], [0.2, 0.0, 0.4], [0.0, 0.0, 0.6],
          [0.0, 0.0, 0.6]]
  initial_base_position: [0.9693571211807412, 0.0, 0.03246256865191301]
  initial_joints: [-0.2, 0.2]
  plan_limits:
    min_tilt_margin: 0.1
    min_force_margin: 0.1
    min_net_force_fraction: 0.85
    max_base_force: 18.0
    max_base_torque: 2.0
    max_joint_torque: [1.0, 1.0]
    max_time_scale: 2.0
  duration: 9.0
  metrics_window_start: 7.0
  controller: {ki: [0.0, 0.0, 0.0], control_period: 0.0}
  actuators: {lag_time_constant: 0.0, delay: 0.0}
  disturbance: null
  uncertainty: null
  simulator_config: {integration_scheme: runge_kutta3, use_error_control: true,
                     max_step_size: 0.01, accuracy: 3.0e-6}

# The paper's example with its platform read from a URDF file (drake_aerial/models/
# paper_arm.urdf: the `paper` model written by hand, with joint limits): the same
# numbers as `paper`, and metrics.json reports the joint limits.
paper_urdf:
  model_file:
    file: package://drake_aerial/paper_arm.urdf
    base_body: base
    end_effector_frame: end_effector
    z1_perp: [0.0, 0.0, 1.0]
  controller:
    <<: *paper_gains

# The paper's example on a rotor-level platform (docs/design.md, "The rotor platform"):
# six rotors 0.3 m from the base COM at 60 degree steps (rotor 0 on +x), spins
# alternating, thrust directions tilted alternately by +-55 degrees about the base x
# axis, in span(z1, z1_perp): the screw asks a lateral-to-normal force ratio
# |<F0, z1>| / <F0, z1_perp> of up to 1.21 = tan(50.4 deg) over [3, 10] s. Thrusts in
# [0, 10] N (hover 4.85 N per rotor, 48 % of f_max), k_m / k_f = 0.016 m (the
# defaults), motors of 10 ms: the lag the paper's compensated 41 ms chain leaves on F0
# and tau0 (the lead stays on the joint torques only, whose 41 ms lag stays). The COM
# integral is held while the allocation is outside the envelope (always, with a
# platform) and runs within 10 cm of the reference only (integral_zone; the paper's 0.3
# m): the rotors' bounded torque (~3 N m against the law's 51 N m near t = 0.56 s)
# makes the start's recovery last ~1.5 s longer, and a wider zone winds the integral up
# on it (docs/design.md, "The rotor platform").
paper_rotors:
  controller:
    <<: *paper_gains
    integral_zone: 0.1
  platform:
    rotors:
      - {position: [0.3, 0.0, 0.0], spin: 1,
         direction: [0.0, -0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [0.15, 0.259807621135, 0.0], spin: -1,
         direction: [0.0, 0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [-0.15, 0.259807621135, 0.0], spin: 1,
         direction: [0.0, -0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [-0.3, 0.0, 0.0], spin: -1,
         direction: [0.0, 0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [-0.15, -0.259807621135, 0.0], spin: 1,
         direction: [0.0, -0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [0.15, -0.259807621135, 0.0], spin: -1,
         direction: [0.0, 0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}

# A platform of our own design from a URDF (drake_aerial/models/inspector_arm.urdf;
# docs/user_guide.md, "The inspector arm"): a hexacopter's three-joint arm (shoulder,
# elbow, wrist roll) with its link frames turned away from the links, off-axis COMs,
# products of inertia, a tilted gripper frame and limits on every joint. The gripper
# moves through waypoints within the arm's reach (30 cm, yaw and tilt changes of
# 0.3 rad) while the elbow and the wrist swing; every joint reference stays inside its
# limits (`plan` reports the margins). The base starts on the reference (its plan's
# first row); the paper's perturbations and gains (the three_joint ones for n = 3), but
# for the wrist's random torque: 5 mN m, not the paper's 0.1 N m, which is 30 times the
# 3.4 mN m the wrist's reference needs (with 0.1 N m: 1.8 cm and 5.5 deg RMS).
inspector:
  model_file:
    file: package://drake_aerial/inspector_arm.urdf
    base_body: airframe
    end_effector_frame: gripper
    z1_perp: [0.0, 0.0, 1.0]
  trajectory: !WaypointTrajectory
    times: [0.0, 3.0, 6.0, 9.0]
    positions: [[0.3189, 0.0, 1.0216], [0.6189, 0.2, 0.9216], [0.8189, -0.1, 0.8216],
                [0.5189, 0.0, 1.0216]]
    rpy: [[2.3868, -1.0476, 2.5087], [2.2402, -0.9211, 2.9312], [2.5241, -1.1247, 2.1871],
          [2.3868, -1.0476, 2.5087]]
  joint_references:
    - {value: 0.7, amplitude: 0.3, frequency: 0.15}
    - {value: 0.0, amplitude: 0.6, frequency: 0.2}
  initial_base_position: [1.0008771336444955e-05, 1.778583519183513e-05, 0.9999684266836759]
  initial_base_rpy: [1.0109713053314468e-05, 0.005103585005639573, -5.5036834642646886e-05]
  initial_joints: [-0.2948906104541057, 0.7, 0.0]
  duration: 10.0
  disturbance: {amplitude: [2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 0.1, 0.1, 0.005]}
  controller:
    <<: *paper_gains
    k_r: [2.0, 2.0, 1.0]
    k_rdot: [0.12, 0.08, 0.04]
    ki_r: [2.0]

# A force task (docs/design.md "Force tasks"): with the paper's perturbations (41 ms lag,
# 1.5 ms delay, random disturbances, 20 % model error), the tool (a compliant probe: a
# 3 cm sphere 5 cm ahead of the end effector, 150 N/m, light dissipation and friction)
# comes to a wall (face at x = 1.47 m, outward normal -x), presses it with 2 N, slides
# 20 cm along it and retreats. The arm is held straight along the normal (r2 = 0), so the
# joint-torque disturbances have no lever on the normal force; the momentum observers
# (paper_compensated, faster) stand in for the slow integrals, which would otherwise wind
# up against the force loop. The normal force loop (systems/force_loop.py) offsets the
# position reference along the normal; metrics over the press at the full force.
wall_push: &wall_push
  controller:
    <<: *paper_gains
    ki: [0.0, 0.0, 0.0]
    ki_r: [0.0, 0.0]
  compensation:
    force_observer: true
    torque_observer: true
    time_constant: 0.02
  joint_references: [{value: 0.0}]
  initial_base_position: [0.9661, 0.0, 0.0]
  initial_joints: [0.0, 0.0]
  environment:
    walls:
      - {position: [1.52, 0.1, 0.0], size: [0.1, 1.0, 1.0], static_friction: 0.1,
         dynamic_friction: 0.1}
    tool: {radius: 0.03, offset: [0.05, 0.0, 0.0], stiffness: 150.0, dissipation: 2.0,
           static_friction: 0.1, dynamic_friction: 0.1}
  force_task:
    normal: [-1.0, 0.0, 0.0]
    desired_force: 2.0
    force_ramp: 1.5
    approach_end: 2.0
    press_end: 4.0
    slide_end: 8.0
    retreat_end: 10.5
    start_position: [1.35, 0.0, 0.0]
    contact_position: [1.39, 0.0, 0.0]
    slide: [0.0, 0.2, 0.0]
    standoff: 0.1
    gain: 0.04
    time_constant: 0.03
    contact_stiffness: 150.0
    max_offset: 0.05
  duration: 11.0
  metrics_window_start: 3.0

# Holding a probe on a vertical pipe (radius 5 cm, axis z, its surface at x = 1.47 m on
# the robot's side) with 2 N for 4 s while the base is disturbed 1.5 times as hard as in
# the paper (random force up to 3 N and torque up to 0.3 N m per axis; the joints' 0.1
# N m), with the paper's model error, lag and delay (the same tool, gains and loop as
# wall_push).
pipe_probe:
  controller:
    <<: *paper_gains
    ki: [0.0, 0.0, 0.0]
    ki_r: [0.0, 0.0]
  compensation:
    force_observer: true
    torque_observer: true
    time_constant: 0.02
  joint_references: [{value: 0.0}]
  initial_base_position: [0.9661, 0.0, 0.0]
  initial_joints: [0.0, 0.0]
  environment:
    pipes:
      - {position: [1.52, 0.0, 0.0], radius: 0.05, length: 1.0, static_friction: 0.1,
         dynamic_friction: 0.1}
    tool: {radius: 0.03, offset: [0.05, 0.0, 0.0], stiffness: 150.0, dissipation: 2.0,
           static_friction: 0.1, dynamic_friction: 0.1}
  force_task:
    normal: [-1.0, 0.0, 0.0]
    desired_force: 2.0
    force_ramp: 1.5
    approach_end: 2.0
    press_end: 4.0
    slide_end: 8.0
    retreat_end: 10.5
    start_position: [1.35, 0.0, 0.0]
    contact_position: [1.39, 0.0, 0.0]
    slide: [0.0, 0.0, 0.0]
    standoff: 0.1
    gain: 0.04
    time_constant: 0.03
    contact_stiffness: 150.0
    max_offset: 0.05
  disturbance:
    amplitude: [3.0, 3.0, 3.0, 0.3, 0.3, 0.3, 0.1]
  duration: 11.0
  metrics_window_start: 3.0


# wall_push on paper_rotors' hexarotor: the same probe, wall, loop and observers (their
# model of the applied input is the rotor path: the allocation with its thrust bounds,
# the 10 ms motors, the delay).
wall_push_rotors:
  controller:
    kp: [36.0, 36.0, 36.0]
    kv: [12.0, 12.0, 12.0]
    ki: [0.0, 0.0, 0.0]
    k_xi: 20.0
    k_omega: 3.0
    k_r: [2.0, 2.0]
    k_rdot: [0.12, 0.08]
    ki_r: [0.0, 0.0]
    acceleration_limit: 8.0
    desired_rate_limit: 10.0
    desired_acceleration_limit: 100.0
    lag_compensation_lead: 0.041
    lag_compensation_pole: 0.01
  compensation:
    force_observer: true
    torque_observer: true
    time_constant: 0.02
  joint_references: [{value: 0.0}]
  initial_base_position: [0.9661, 0.0, 0.0]
  initial_joints: [0.0, 0.0]
  environment:
    walls:
      - {position: [1.52, 0.1, 0.0], size: [0.1, 1.0, 1.0], static_friction: 0.1,
         dynamic_friction: 0.1}
    tool: {radius: 0.03, offset: [0.05, 0.0, 0.0], stiffness: 150.0, dissipation: 2.0,
           static_friction: 0.1, dynamic_friction: 0.1}
  force_task:
    normal: [-1.0, 0.0, 0.0]
    desired_force: 2.0
    force_ramp: 1.5
    approach_end: 2.0
    press_end: 4.0
    slide_end: 8.0
    retreat_end: 10.5
    start_position: [1.35, 0.0, 0.0]
    contact_position: [1.39, 0.0, 0.0]
    slide: [0.0, 0.2, 0.0]
    standoff: 0.1
    gain: 0.04
    time_constant: 0.03
    contact_stiffness: 150.0
    max_offset: 0.05
  duration: 11.0
  metrics_window_start: 3.0
  platform:
    rotors:
      - {position: [0.3, 0.0, 0.0], spin: 1,
         direction: [0.0, -0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [0.15, 0.259807621135, 0.0], spin: -1,
         direction: [0.0, 0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [-0.15, 0.259807621135, 0.0], spin: 1,
         direction: [0.0, -0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [-0.3, 0.0, 0.0], spin: -1,
         direction: [0.0, 0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [-0.15, -0.259807621135, 0.0], spin: 1,
         direction: [0.0, -0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}
      - {position: [0.15, -0.259807621135, 0.0], spin: -1,
         direction: [0.0, 0.819152044289, 0.573576436351],
         thrust_min: 0.0, thrust_max: 10.0, time_constant: 0.01}

# A robot as its authors would publish it: the shipped xacro of a tilted hexarotor with a
# three-joint arm (drake_aerial/models/hexarotor_arm/: its base link off the COM, an
# inertia link, an IMU link and a mounting plate welded to it, six rotor links on
# continuous joints, damped joints, .dae collision meshes), its rotors read from its
# rotor links. It gives no gains, no trajectory and no start: the run flies the robot's
# own defaults (gains scaled from the paper's, a screw sized to the arm, the start on the
# reference), with the paper's actuators and disturbance, the wrist's random torque
# scaled to its gain (5 mN m: the paper's 0.1 N m is 1.4 rad against its 0.072 N m/rad).
# Its rotors tilted 65 deg (the xacro's argument; its default 55 deg is short of the
# 55.1 deg lateral-to-normal ratio the screw asks at 7.23 s: 78 cm RMS, rotors at their
# bounds 40 % of the window). Seed 0: 0.65 cm, 1.0 deg RMS.
hexarotor_arm:
  model: !ModelFile
    file: package://drake_aerial/hexarotor_arm/urdf/hexarotor_arm.urdf.xacro
    base_body: base_link
    end_effector_frame: tool0
    xacro_args: {rotor_tilt_deg: '65'}
  disturbance: {amplitude: [2.0, 2.0, 2.0, 0.2, 0.2, 0.2, 0.1, 0.1, 0.005]}
  platform:
    rotor_links: [rotor_0, rotor_1, rotor_2, rotor_3, rotor_4, rotor_5]
    rotor_defaults: {thrust_min: 0.0, thrust_max: 20.0, time_constant: 0.01}

# The sensors of a research lab's aerial manipulator (docs/user_guide.md, "Sensors"): a
# consumer MEMS IMU at 1 kHz (0.014 deg/s/sqrt(Hz), 175 micro-g/sqrt(Hz), their bias
# walks), motion capture at 120 Hz one period late (8.3 ms: latencies are whole periods,
# and a system of about 10 ms at 120 Hz delivers each sample one period on), 1 mm and
# 0.2 deg, 14-bit joint encoders at the control rate, and the state estimator. Retuned
# for sensing: the joints' alpha-beta filter at 1000 Hz, at the encoders' 1024 Hz the
# reading and its backward difference (rate lag 0.49 ms), instead of 30 Hz (10 ms): the
# paper's joint channel, stiff against the arm's small inertia, takes no more than about
# a millisecond of rate lag (measured: docs/results.md, "Flying on the sensors").
_realistic_sensors: &realistic_sensors
  imu: {}
  pose_sensor: {rate_hz: 120.0, latency_periods: 1, position_noise_m: 0.001,
                attitude_noise_rad: 0.0034906585039886592}
  joint_encoders: {bits: 14}
  estimator: {joint_filter_bandwidth_hz: 1000.0}

# The paper's example (everything on, the paper's gains) flown on the realistic sensors
# and the state estimator in place of the true state: every law and observer reads the
# estimate, the metrics the truth.
paper_sensed:
  controller:
    <<: *paper_gains
  sensors: *realistic_sensors

# wall_push on the realistic sensors: the force loop reads the wrist sensor as before,
# the laws and the momentum observers the estimate.
wall_push_sensed:
  <<: *wall_push
  sensors: *realistic_sensors

