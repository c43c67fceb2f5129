"""What the sensors cost the shape law's channels, for ``plan``: each channel's delay
margin on the true state and on the estimate (sensing.margins), at the scenario's start
configuration, and the sensor rates below which the linearised loop loses it."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drake_aerial.control.gain_scaling import ChannelInertias, shape_mass_matrix
from drake_aerial.model.plant import StateLayout
from drake_aerial.sensing.joint_filter import alpha_beta_gains
from drake_aerial.sensing.margins import (
    Actuation, Channel, delay_margin, greatest_stable, gyroscope_response,
    joint_filter_response, least_stable, scaled, true_state)
from drake_aerial.systems.actuators import delay_steps

#: The highest rate (Hz) searched for the edge of a sensor's rate.
HIGHEST_RATE = 1.0e5
#: The range of the factor on a channel's gains searched for its edge.
GAIN_FACTORS = (1.0e-3, 1.0e3)


@dataclass(frozen=True)
class ChannelMargin:
    name: str            # "attitude", "joint 1", ...
    gains: str           # "k_xi 20, k_omega 3"
    channel: Channel
    truth: object        # sensing.margins.Margin on the true state
    sensed: object       # ... on the sensors' estimate
    rate_name: str       # the sensor rate that sets the channel's lag
    rate_hz: float       # its value in the scenario
    least_rate_hz: float  # the least at which the channel keeps a margin (nan: none)
    gain_factor: float        # the greatest factor on both gains keeping a margin
    gain_factor_truth: float  # ... on the true state


def _gain_factor(channel: Channel, act: Actuation, sensing=true_state) -> float:
    """The greatest factor on the channel's two gains that keeps a positive margin."""
    return greatest_stable(
        lambda factor: delay_margin(scaled(channel, factor), act, sensing).stable,
        *GAIN_FACTORS)


def actuation(scenario, platform=None, *, base: bool = False) -> Actuation:
    """The scenario's actuation between the law's command and a joint's torque (or, with
    ``base``, the base's): its delay on every channel, its lag and the lag compensator;
    on a rotor platform (loop.rotors) the base's torque goes through the motors instead
    (the slowest rotor's time constant, no compensator), the joints' as without one."""
    config, actuators = scenario.controller, scenario.actuators
    h = config.control_period
    lag = actuators.lag_time_constant if actuators.has_lag else 0.0
    lead = config.lag_compensation_lead
    if platform is not None and base:
        lag, lead = float(max(platform.time_constants())), None
    return Actuation(
        control_period=h,
        delay_steps=delay_steps(actuators.delay, h) if actuators.has_delay else 0,
        lag_time_constant=lag, lead=lead, pole=config.lag_compensation_pole)


def channel_inertias(resolved) -> ChannelInertias:
    """The channels' effective inertias on the true model at the scenario's start."""
    scenario = resolved.scenario
    q = StateLayout.make_q(resolved.initial_rotation,
                           np.asarray(scenario.initial_base_position, dtype=float),
                           np.asarray(scenario.initial_joints, dtype=float))
    return ChannelInertias.of(shape_mass_matrix(
        resolved.parameters, q, model_url=resolved.model.url))


def channel_margins(resolved) -> list[ChannelMargin]:
    """The attitude channel (its smallest principal inertia, the fastest axis) and every
    joint channel, on the estimate of the scenario's sensors (which must be on)."""
    scenario = resolved.scenario
    sensors, config = scenario.sensors, scenario.controller
    act, h = actuation(scenario, resolved.platform), config.control_period
    base_act = actuation(scenario, resolved.platform, base=True)
    inertias = channel_inertias(resolved)
    margins = []
    attitude = Channel(inertias.attitude_scalar, config.k_xi, config.k_omega)
    imu_rate = sensors.imu.rate_hz
    gyroscope = gyroscope_response(1.0 / imu_rate)
    margins.append(ChannelMargin(
        name="attitude", gains=f"k_xi {config.k_xi:.3g}, k_omega {config.k_omega:.3g}",
        channel=attitude, truth=delay_margin(attitude, base_act),
        sensed=delay_margin(attitude, base_act, gyroscope),
        rate_name="sensors.imu.rate_hz", rate_hz=imu_rate,
        least_rate_hz=least_stable(lambda f: delay_margin(
            attitude, base_act, gyroscope_response(1.0 / f)).stable, 1.0, HIGHEST_RATE),
        gain_factor=_gain_factor(attitude, base_act, gyroscope),
        gain_factor_truth=_gain_factor(attitude, base_act)))
    bandwidth = sensors.estimator.joint_filter_bandwidth_hz

    def filtered(f):
        return joint_filter_response(*alpha_beta_gains(f, h), h)
    k_r = np.broadcast_to(np.asarray(config.k_r, dtype=float), inertias.joints.shape)
    k_rdot = np.broadcast_to(np.asarray(config.k_rdot, dtype=float), inertias.joints.shape)
    for j, inertia in enumerate(inertias.joints):
        channel = Channel(float(inertia), float(k_r[j]), float(k_rdot[j]))
        margins.append(ChannelMargin(
            name=f"joint {j + 1}", gains=f"k_r {k_r[j]:.3g}, k_rdot {k_rdot[j]:.3g}",
            channel=channel, truth=delay_margin(channel, act),
            sensed=delay_margin(channel, act, filtered(bandwidth)),
            rate_name="sensors.estimator.joint_filter_bandwidth_hz", rate_hz=bandwidth,
            least_rate_hz=least_stable(lambda f, c=channel: delay_margin(
                c, act, filtered(f)).stable, 0.1, HIGHEST_RATE),
            gain_factor=_gain_factor(channel, act, filtered(bandwidth)),
            gain_factor_truth=_gain_factor(channel, act)))
    return margins


def _ms(seconds: float) -> str:
    return "no crossover" if math.isinf(seconds) else f"{1e3 * seconds:.3g} ms"


def _edge(margin: ChannelMargin) -> str:
    if math.isnan(margin.least_rate_hz):
        return f"unstable at every {margin.rate_name} up to {HIGHEST_RATE:g}"
    return (f"stable for {margin.rate_name} >= {margin.least_rate_hz:.3g} (it is "
            f"{margin.rate_hz:.4g})")


def margin_lines(resolved) -> list[str]:
    """plan's lines: the channel the sensors limit most (the least delay margin on the
    estimate, of those with a margin on the true state) and the attitude channel, each
    with its margins, the greatest factor on its gains that keeps one (on the estimate
    and on the true state) and the sensor rate its linearised loop needs; and a line
    naming the channels without a margin on the true state (where the linearised model
    does not describe the flown loop); none without sensors."""
    scenario = resolved.scenario
    if scenario.sensors is None or not scenario.sensors.enabled \
            or scenario.controller.control_period <= 0:
        return []
    margins = channel_margins(resolved)
    judged = [m for m in margins if m.truth.stable] or margins[:1]
    tightest = min(judged, key=lambda m: m.sensed.delay_margin)
    lines = []
    for margin in dict.fromkeys([tightest, margins[0]]):
        what = (f"sensors limit the {margin.name} gains most" if margin is tightest
                else f"sensors: the {margin.name} gains")
        lines.append(
            f"  {what} ({margin.gains} on "
            f"{margin.channel.inertia:.3g} kg m^2): delay margin "
            f"{_ms(margin.sensed.delay_margin)} on the estimate "
            f"({_ms(margin.truth.delay_margin)} on the true state), gains up to "
            f"x{margin.gain_factor:.3g} (x{margin.gain_factor_truth:.3g}); {_edge(margin)}")
    unjudged = [m.name for m in margins if not m.truth.stable]
    if unjudged:
        lines.append(f"  sensors: {', '.join(unjudged)} without a margin on the true state "
                     "too (its linearised channel alone is unstable there, which the "
                     "per-channel model cannot tell from the flown loop): not judged")
    return lines


__all__ = ["ChannelMargin", "actuation", "channel_inertias", "channel_margins",
           "margin_lines"]
