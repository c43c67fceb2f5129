"""Sensor-quality factors of a sweep: named numeric fields of a scenario's ``sensors:``
block (``pose_sensor.latency_periods``, ``imu.gyro_noise_density``,
``estimator.joint_filter_bandwidth_hz``, ...) set on a grid, each sample's scenario a
valid scenario with the values written in.

(No `from __future__ import annotations`: Drake's yaml_load_typed reads field types at
run time.)
"""

import dataclasses
import math
import typing
from dataclasses import dataclass, field

from drake_aerial.sensing.config import SensorsConfig
from drake_aerial.validation import BadInputError

#: How the sensor factors combine: every combination, or one at a time (the others at
#: the scenario's own values).
DESIGNS = ("product", "one_at_a_time")


@dataclass
class SensorSampling:
    # A numeric field below the scenario's ``sensors:``, dotted: pose_sensor.rate_hz,
    # pose_sensor.latency_periods, imu.rate_hz, imu.gyro_noise_density,
    # joint_encoders.bits, estimator.joint_filter_bandwidth_hz, ... The scenario must
    # have that sensor (sensors.pose_sensor, ...).
    name: str = ""
    # The grid: sample i takes one entry (see Sweep.sensor_design).
    values: list[float] = field(default_factory=list)
    # The values multiply the scenario's own value (a noise "x 10"); else they are the
    # field's value. A whole-number field (latency_periods, bits) takes values only.
    scale: bool = False


def _unwrap(hint):
    """The dataclass or number type of a field's type hint (Optional[X] is X)."""
    if typing.get_origin(hint) is typing.Union:
        options = [o for o in typing.get_args(hint) if o is not type(None)]
        if len(options) == 1:
            return options[0]
    return hint


def field_type(name: str, where: str) -> type:
    """int or float: the type of the numeric sensors field ``name`` (dotted below
    ``sensors``); a one-line BadInputError naming ``where`` otherwise."""
    parts = name.split(".") if name else [""]
    kind = SensorsConfig
    for depth, part in enumerate(parts):
        if not (isinstance(kind, type) and dataclasses.is_dataclass(kind)):
            raise BadInputError(f"{where}.name={name!r}: sensors.{'.'.join(parts[:depth])} "
                                "is a number, it has no fields")
        hints = typing.get_type_hints(kind)
        if part not in hints:
            raise BadInputError(f"{where}.name={name!r}: {part!r} is not a field of "
                                f"{'sensors.' + '.'.join(parts[:depth]) if depth else 'sensors'}"
                                f" ({', '.join(sorted(hints))})")
        kind = _unwrap(hints[part])
    if kind not in (int, float):
        raise BadInputError(f"{where}.name={name!r} is not a number of the sensors "
                            f"(its type is {getattr(kind, '__name__', kind)})")
    return kind


def check_sampling(sampling: SensorSampling, where: str) -> None:
    """The name, the values and scale of one factor (not yet against a scenario)."""
    kind = field_type(sampling.name, where)
    if not sampling.values:
        raise BadInputError(f"{where} ({sampling.name}): values must list at least one "
                            "value")
    for value in sampling.values:
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise BadInputError(f"{where} ({sampling.name}): value {value!r} is not a "
                                "finite number")
        if kind is int and not sampling.scale and value != int(value):
            raise BadInputError(f"{where} ({sampling.name}): value {value!r} is not a "
                                "whole number")
    if sampling.scale and kind is int:
        raise BadInputError(f"{where} ({sampling.name}): a whole-number field takes "
                            "values, not scale: true")
    if len(set(sampling.values)) != len(sampling.values):
        raise BadInputError(f"{where} ({sampling.name}): values {sampling.values!r} "
                            "repeat an entry")


def _parent(sensors: SensorsConfig, name: str, where: str):
    """The config object holding the field ``name`` in ``sensors`` (it must be set)."""
    node, parts = sensors, name.split(".")
    for depth, part in enumerate(parts[:-1]):
        node = getattr(node, part)
        if node is None:
            raise BadInputError(f"{where}.name={name!r}: the scenario has no "
                                f"sensors.{'.'.join(parts[:depth + 1])} (add it to the "
                                "scenario, e.g. --scenario_text)")
    return node, parts[-1]


def read_value(sensors: SensorsConfig, name: str, where: str = "sensors"):
    node, leaf = _parent(sensors, name, where)
    return getattr(node, leaf)


def set_value(sensors: SensorsConfig, sampling: SensorSampling, entry: float,
              where: str) -> float:
    """Sets the factor's field to ``entry`` (times the scenario's value with scale);
    returns the value set."""
    node, leaf = _parent(sensors, sampling.name, where)
    if field_type(sampling.name, where) is int:
        value = int(entry)
    else:
        value = float(entry) * (float(getattr(node, leaf)) if sampling.scale else 1.0)
    setattr(node, leaf, value)
    return value


def axes(samplings: list[SensorSampling], design: str) -> list[list[tuple]]:
    """The grid's axes, each a list of points, a point a tuple of (factor index, entry):
    one axis per factor (product) or one axis of every factor's entries in turn
    (one_at_a_time)."""
    per_factor = [[((i, v),) for v in s.values] for i, s in enumerate(samplings)]
    if design == "product" or not per_factor:
        return per_factor
    return [[point for axis in per_factor for point in axis]]


__all__ = ["DESIGNS", "SensorSampling", "field_type", "check_sampling", "read_value",
           "set_value", "axes"]
