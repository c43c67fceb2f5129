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
