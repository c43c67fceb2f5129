"""One builder of the actuator chain: the closed loop's chain and the controller's model of
it (ActuatorModel, the wrench observer's applied input) are the same systems."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import make_simulator


@pytest.mark.parametrize("text", [
    "",                                                   # compensator, delay and lag
    ", controller: {lag_compensation_lead: 0.0}",         # no compensator
    ", actuators: {lag_enabled: false, delay_enabled: false}",
])
def test_the_observers_model_of_the_chain_applies_what_the_actuators_apply(text):
    """With the scenario's nominal actuators the model's output is the chain's own, at
    every time of a run (the same systems on the same command, the same steps)."""
    scenario = load_scenario(scenario_name="paper_compensated",
                             scenario_text="{duration: 0.2%s}" % text)
    closed_loop = build_diagram(scenario)
    model = closed_loop.diagram.GetSubsystemByName("actuator_model")
    names = [s.get_name() for s in model.GetSystems()]
    assert ("lag_compensator" in names) == (scenario.controller.lag_compensation_lead
                                            is not None)
    assert (closed_loop.actuation.compensator is not None) == ("lag_compensator" in names)
    simulator, _ = make_simulator(closed_loop)
    assert isinstance(simulator, Simulator)
    simulator.Initialize()
    context = simulator.get_context()
    actuators = closed_loop.actuation.actuators
    moved = False
    for t in np.linspace(0.01, scenario.duration, 8):
        simulator.AdvanceTo(t)
        actual = actuators.GetOutputPort("applied").Eval(
            actuators.GetMyContextFromRoot(context))
        np.testing.assert_array_equal(
            model.GetOutputPort("applied").Eval(model.GetMyContextFromRoot(context)), actual)
        moved |= not np.array_equal(actual, closed_loop.trim)
    assert moved  # the command changed: the equality is not that of two constants
