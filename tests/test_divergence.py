"""The shape controller's tick stops a run whose plant state leaves the divergence bound."""

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.run import DIVERGENCE_STATE_BOUND, simulate


def test_a_runaway_state_stops_the_run_as_diverged():
    spin = 2.0 * DIVERGENCE_STATE_BOUND  # rad/s: beyond the bound from the first step
    result = simulate(load_scenario(scenario_text=(
        f"{{duration: 1.0, initial_base_angular_velocity: [0.0, {spin}, 0.0]}}")))
    assert result.diverged
    assert result.sim_time < 0.01


def test_a_bounded_run_is_not_diverged():
    result = simulate(load_scenario(scenario_text="{duration: 0.05}"))
    assert not result.diverged and result.sim_time == 0.05
