"""The lag compensator against closed forms: ahead of the actuator lag it leaves a first
order lag with its own pole; started at the trim it adds nothing."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, FirstOrderLowPassFilter

from drake_aerial.control.config import ControllerConfig
from drake_aerial.systems.lag_compensator import lag_compensator, set_trim


def _chain(lead, pole, lag, step):
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.asarray(step, float)))
    compensator = builder.AddSystem(lag_compensator(lead=lead, pole=pole, size=len(step)))
    filter_ = builder.AddSystem(FirstOrderLowPassFilter(lag, len(step)))
    builder.Connect(source.get_output_port(), compensator.get_input_port())
    builder.Connect(compensator.get_output_port(), filter_.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.get_mutable_integrator().set_target_accuracy(1e-10)
    return diagram, simulator, compensator, filter_


@pytest.mark.parametrize("pole", [0.01, 0.02])
def test_lead_cancels_the_actuator_lag(pole):
    step = [1.0, -2.0, 0.5]
    _, simulator, _, filter_ = _chain(0.041, pole, 0.041, step)
    context = simulator.get_mutable_context()
    for t in (0.005, 0.02, 0.05, 0.1):
        simulator.AdvanceTo(t)
        applied = filter_.get_output_port().Eval(filter_.GetMyContextFromRoot(context))
        np.testing.assert_allclose(applied, np.asarray(step) * (1.0 - np.exp(-t / pole)),
                                   rtol=1e-7, atol=1e-9)


def test_started_at_the_trim_the_output_is_the_input():
    trim = np.array([3.0, 24.0, 0.1, -0.2, 0.3])
    diagram, simulator, compensator, _ = _chain(0.041, 0.01, 0.041, trim)
    context = simulator.get_mutable_context()
    set_trim(compensator, context, trim)
    for t in (0.0, 0.01, 0.1):
        simulator.AdvanceTo(t)
        np.testing.assert_allclose(compensator.get_output_port().Eval(
            compensator.GetMyContextFromRoot(context)), trim, rtol=1e-12)


def test_bad_settings_name_the_field():
    with pytest.raises(ValueError, match="lag_compensation_lead"):
        ControllerConfig(lag_compensation_lead=-1.0).validate(2)
    with pytest.raises(ValueError, match="lag_compensation_pole"):
        ControllerConfig(lag_compensation_lead=0.041, lag_compensation_pole=0.0).validate(2)
