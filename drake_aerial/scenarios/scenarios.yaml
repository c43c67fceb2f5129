# Shipped scenarios. Each top-level key is a scenario name for --scenario_name; fields
# left out take the defaults of drake_aerial.scenario.Scenario (the paper's example).

# The paper's numerical example (section IV, DESIGN.md section 4), in Drake's z-up frames.
paper: {}

# The three-joint arm (joints 2 and 3 with non-parallel axes) on the paper's screw.
three_joint:
  model: three_joint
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
