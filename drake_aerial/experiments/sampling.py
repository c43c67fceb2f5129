"""What a Monte Carlo sweep samples: the typed ``Sweep`` description (YAML, read like a
scenario) and the samples drawn from it, each a full Scenario written out as YAML.

(No `from __future__ import annotations`: Drake's yaml_load_typed reads field types at
run time.)

Sample i draws from numpy's ``default_rng([sweep.seed, i, stream])``, one stream per kind
of quantity, so a sample does not depend on how many are drawn (a sweep can be extended
with ``--resume``) nor on which other kinds are sampled. Everything drawn is written into
the sample's Scenario explicitly (``random_seed``, ``uncertainty.factors``, the initial
state, the gains), so that the YAML file reruns the sample exactly.
"""

import copy
import dataclasses
import hashlib
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RollPitchYaw

from drake_aerial.experiments.sensor_factors import (
    DESIGNS, SensorSampling, axes, check_sampling, set_value)
from drake_aerial.model.model_file import ModelFile, resolve_path
from drake_aerial.model.uncertainty import inertial_factors
from drake_aerial.model.spec import resolve_model
from drake_aerial.scenario import (
    MAX_SEED, Scenario, load_named, scenario_yaml, with_robot_defaults)
from drake_aerial.scenario_files import one_line_errors
from drake_aerial.validation import BadInputError, check_fields

SWEEPS_FILE = Path(__file__).resolve().parent.parent / "scenarios" / "sweeps.yaml"
DEFAULT_SWEEP_NAME = "perturbed"
#: The random streams of a sample (the third entry of its numpy seed).
_SEED_STREAM, _INERTIA_STREAM, _STATE_STREAM, _GAIN_STREAM, _WALL_STREAM = range(5)


@dataclass
class GainSampling:
    # A gain of the controller (a ControllerConfig field: kp, k_xi, k_r, ...); a list
    # gain takes the sampled value in every entry.
    name: str = ""
    # Drawn uniformly from [low, high] for every sample ...
    low: float = 0.0
    high: float = 0.0
    # ... or, when given, a grid: sample i takes entry i mod G of the product of the
    # grids of all gains that have values (G points).
    values: list[float] = field(default_factory=list)


@dataclass
class Sweep:
    # Seed of the sweep's draws (sample i draws from default_rng([seed, i, stream])).
    seed: int = 0
    # Each sample draws its own random_seed (the disturbance); else the scenario's.
    disturbance_seeds: bool = True
    # Each sample draws the controller-model inertia factors in the scenario's
    # uncertainty.range (as the scenario's own draw does); else the scenario's factors.
    inertia_factors: bool = True
    # Initial-state perturbations about the scenario's start, uniform in [-a, a] for each
    # component: base position (m, per axis), base roll-pitch-yaw (rad, per angle),
    # joints (rad, per joint).
    base_position: float = 0.0
    base_rpy: float = 0.0
    joints: float = 0.0
    # Controller gains to sample (ranges or grids).
    gains: list[GainSampling] = field(default_factory=list)
    # The scenario's walls (environment.walls: the plant's world, which the controller
    # does not model), each perturbed on its own: moved along its normal (its own x
    # axis) uniformly in [-a, a] (m), its stiffness scaled uniformly in [1 - s, 1 + s].
    wall_offset: float = 0.0
    wall_stiffness: float = 0.0
    # Sensor-quality factors (named fields of the scenario's sensors: block) on grids,
    # combined with the gains' grids: sample i takes entry i mod G of the product of the
    # gains' grids and the sensors' (the sensors' varying fastest).
    sensors: list[SensorSampling] = field(default_factory=list)
    # How the sensor factors combine: "product" (every combination) or "one_at_a_time"
    # (each factor's values in turn, the others at the scenario's own values).
    sensor_design: str = "product"

    def validate(self) -> "Sweep":
        check_fields(self, "sweep.")
        if not 0 <= self.seed <= MAX_SEED:
            raise BadInputError(f"sweep.seed={self.seed!r} must be in [0, 2^32 - 1]")
        for name in ("base_position", "base_rpy", "joints", "wall_offset"):
            if getattr(self, name) < 0:
                raise BadInputError(f"sweep.{name}={getattr(self, name)!r} must be >= 0")
        if not 0 <= self.wall_stiffness < 1:
            raise BadInputError(f"sweep.wall_stiffness={self.wall_stiffness!r} must be in "
                                "[0, 1) (a factor in [1 - s, 1 + s] keeps walls stiff)")
        gain_names = {f.name for f in dataclasses.fields(_controller_type())}
        for i, gain in enumerate(self.gains):
            if gain.name not in gain_names:
                raise BadInputError(f"sweep.gains[{i}].name={gain.name!r} is not a controller "
                                    f"setting ({', '.join(sorted(gain_names))})")
            if not gain.values and not gain.low <= gain.high:
                raise BadInputError(f"sweep.gains[{i}] ({gain.name}): low={gain.low!r} "
                                    f"must be <= high={gain.high!r}")
        if self.sensor_design not in DESIGNS:
            raise BadInputError(f"sweep.sensor_design={self.sensor_design!r} is not one of "
                                f"{', '.join(DESIGNS)}")
        for i, sampling in enumerate(self.sensors):
            check_sampling(sampling, f"sweep.sensors[{i}]")
        return self


def _controller_type():
    return typing.get_type_hints(Scenario)["controller"]


def load_sweep(*, filename=None, sweep_name=None, sweep_text: str = "{}") -> Sweep:
    """The named sweep of a YAML file (default: the shipped sweeps.yaml), then
    ``sweep_text`` on top; errors are one-line BadInputErrors."""
    return load_named(Sweep, "sweep", SWEEPS_FILE if filename is None else filename,
                      sweep_name or DEFAULT_SWEEP_NAME, sweep_text).validate()


@dataclass
class Sample:
    """One run of a sweep: its full scenario (as the YAML text written out) and what was
    sampled for it."""
    index: int
    name: str
    scenario_yaml: str  # {name: scenario}, loadable with --scenario_name name
    parameters: dict    # the sampled quantities (JSON)
    inputs: str = ""    # the digest of the files the scenario reads ("": none)

    @property
    def digest(self) -> str:
        """Identifies the sample's scenario and the contents of the files it reads: a
        resumed sweep checks it."""
        text = self.scenario_yaml if not self.inputs else \
            f"{self.scenario_yaml}\0{self.inputs}"
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def read_files(config, path: str = "") -> dict[str, str]:
    """{dotted field: file path} of every ``*_file`` field set in the dataclass tree
    ``config`` (e.g. ``trajectory.knots_file``), and of a model file (``model_file.file``,
    a package:// URL resolved; not the meshes it names)."""
    found = {}
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        for f in dataclasses.fields(config):
            value, name = getattr(config, f.name), f"{path}{f.name}"
            if isinstance(config, ModelFile) and f.name == "file":
                try:
                    found[name] = str(resolve_path(config))
                except BadInputError:  # the scenario's validation says why
                    found[name] = value
            elif f.name.endswith("_file") and isinstance(value, str) and value:
                found[name] = value
            elif isinstance(value, list):
                for i, item in enumerate(value):
                    found.update(read_files(item, f"{name}[{i}]."))
            else:
                found.update(read_files(value, f"{name}."))
    return found


def inputs_digest(scenario: Scenario) -> str:
    """The SHA-256 of the contents of every file ``scenario`` reads ("" when none): an
    edited file makes other samples."""
    files = read_files(scenario)
    if not files:
        return ""
    digest = hashlib.sha256()
    for field_name, filename in sorted(files.items()):
        digest.update(f"{field_name}={filename}\0".encode())
        try:
            with open(filename, "rb") as f:
                for chunk in iter(lambda: f.read(1 << 20), b""):
                    digest.update(chunk)
        except OSError:  # the scenario's validation says why
            digest.update(b"\0unreadable")
    return digest.hexdigest()


def _sample(index: int, name: str, scenario: Scenario, parameters: dict,
            inputs: str) -> Sample:
    try:
        with one_line_errors(f"sample {name!r}"):
            scenario.validate()
    except BadInputError as e:  # which sample's drawn values are bad
        raise BadInputError(f"sample {name!r}: {e}") from None
    return Sample(index=index, name=name, parameters=parameters, inputs=inputs,
                  scenario_yaml=scenario_yaml(scenario, child_name=name))


def _set_factors(scenario: Scenario, seed: int, *, anew: bool = False) -> list[float]:
    """Writes the scenario's model-error factors for ``seed`` explicitly (its own explicit
    factors, unless drawn ``anew`` in its range); returns them (empty without a model
    error: the scenario's own rule)."""
    if scenario.uncertainty is None:
        return []
    if anew:
        scenario.uncertainty.factors = []
    scenario.uncertainty.factors = inertial_factors(
        scenario.uncertainty, resolve_model(scenario.model_spec()).parameters, seed)
    return list(scenario.uncertainty.factors)


def seed_samples(scenario: Scenario, seeds: list[int]) -> list[Sample]:
    """``--seeds``: the scenario once per seed, exactly as ``random_seed: SEED`` runs it
    (its factors drawn from the seed, written out)."""
    scenario = with_robot_defaults(scenario)  # (a robot's own, as fields)
    repeated = sorted({seed for seed in seeds if seeds.count(seed) > 1})
    if repeated:
        raise BadInputError(f"--seeds lists seed {repeated[0]} more than once")
    samples, inputs = [], inputs_digest(scenario)
    for index, seed in enumerate(seeds):
        run = copy.deepcopy(scenario)
        run.random_seed = int(seed)
        factors = _set_factors(run, run.random_seed)
        samples.append(_sample(index, f"seed_{seed}", run, {
            "random_seed": run.random_seed, "inertia_factors": factors}, inputs))
    return samples


def _grid_axes(sweep: Sweep) -> list[list[tuple]]:
    """The grid's axes in order, each a list of points, a point a tuple of entries
    ("gain", name, value) or ("sensor", factor index, value): the gains' grids, then the
    sensors' (sensor_factors.axes)."""
    gains = [[(("gain", g.name, v),) for v in g.values] for g in sweep.gains if g.values]
    sensors = [[tuple(("sensor", i, v) for i, v in point) for point in axis]
               for axis in axes(sweep.sensors, sweep.sensor_design)]
    return gains + sensors


def _grid_point(sweep: Sweep, index: int) -> tuple[dict, list[tuple]]:
    """Entry ``index`` mod G of the product of the grid's axes (itertools.product's
    order: the last axis varies fastest), found without building the G points (a grid of
    a few gains of many values each is more points than memory holds): the gains
    {name: value} and the sensor entries [(factor index, value)]."""
    grid = _grid_axes(sweep)
    if not grid:
        return {}, []
    entries, rest = [], index % math.prod(len(axis) for axis in grid)
    for axis in reversed(grid):
        rest, i = divmod(rest, len(axis))
        entries.extend(axis[i])
    entries.reverse()
    gains = {name: value for kind, name, value in entries if kind == "gain"}
    return gains, [(i, value) for kind, i, value in entries if kind == "sensor"]


def _set_gain(scenario: Scenario, name: str, value: float) -> None:
    current = getattr(scenario.controller, name)
    setattr(scenario.controller, name,
            [float(value)] * len(current) if isinstance(current, list) else value)


def draw_samples(scenario: Scenario, sweep: Sweep, count: int) -> list[Sample]:
    """``--samples N``: samples 0..count-1 of ``sweep`` about ``scenario``."""
    scenario = with_robot_defaults(scenario)  # (a robot's own, as fields)
    sweep.validate()
    samples, inputs = [], inputs_digest(scenario)
    for index in range(count):
        def rng(stream):
            return np.random.default_rng([sweep.seed, index, stream])
        run = copy.deepcopy(scenario)
        if sweep.disturbance_seeds:
            run.random_seed = int(rng(_SEED_STREAM).integers(0, MAX_SEED + 1))
        if sweep.inertia_factors:  # drawn anew in the scenario's range
            factors = _set_factors(run, int(rng(_INERTIA_STREAM).integers(0, MAX_SEED + 1)),
                                   anew=True)
        else:
            factors = _set_factors(run, run.random_seed)
        state = rng(_STATE_STREAM)
        n = len(run.initial_joints)
        offsets = {
            "base_position_offset_m": state.uniform(-1, 1, 3) * sweep.base_position + 0.0,
            "base_rpy_offset_rad": state.uniform(-1, 1, 3) * sweep.base_rpy + 0.0,
            "joint_offsets_rad": state.uniform(-1, 1, n) * sweep.joints + 0.0}
        run.initial_base_position = list(np.add(run.initial_base_position,
                                                offsets["base_position_offset_m"]))
        run.initial_base_rpy = list(np.add(run.initial_base_rpy,
                                           offsets["base_rpy_offset_rad"]))
        run.initial_joints = list(np.add(run.initial_joints, offsets["joint_offsets_rad"]))
        gains, sensor_entries = _grid_point(sweep, index)
        draws = rng(_GAIN_STREAM)
        for gain in sweep.gains:
            if not gain.values:
                gains[gain.name] = float(draws.uniform(gain.low, gain.high))
        for name, value in gains.items():
            _set_gain(run, name, value)
        parameters = {"random_seed": run.random_seed,
                      "inertia_factors": factors,
                      **{key: [float(v) for v in value] for key, value in offsets.items()},
                      "gains": gains}
        if sweep.sensors:
            parameters.update(_set_sensors(run, sweep, sensor_entries))
        if (sweep.wall_offset > 0 or sweep.wall_stiffness > 0) and run.environment.walls:
            parameters.update(_perturb_walls(run, sweep, rng(_WALL_STREAM)))
        samples.append(_sample(index, f"sample_{index:04d}", run, parameters, inputs))
    return samples


def _set_sensors(run: Scenario, sweep: Sweep, entries: list[tuple]) -> dict:
    """Writes the sensor factors' values of one grid point into ``run``'s sensors (in
    place); returns what was set: ``sensors`` {name: value set} and, for each factor of
    the point, ``sensor_entries`` {name: its grid entry (a scale factor with scale)}."""
    if run.sensors is None or not run.sensors.enabled:
        raise BadInputError(f"sweep.sensors[0].name={sweep.sensors[0].name!r}: the "
                            "scenario has no sensors (a scenario with sensors: e.g. "
                            "paper_sensed)")
    values, grid_entries = {}, {}
    for i, entry in entries:
        sampling = sweep.sensors[i]
        values[sampling.name] = set_value(run.sensors, sampling, entry,
                                          f"sweep.sensors[{i}]")
        grid_entries[sampling.name] = entry
    return {"sensors": values, "sensor_entries": grid_entries}


def _perturb_walls(run: Scenario, sweep: Sweep, draws) -> dict:
    """Moves each wall of ``run`` along its normal and scales its stiffness (in place);
    returns what was drawn."""
    offsets, factors = [], []
    for wall in run.environment.walls:
        offset, factor = draws.uniform(-1, 1, 2) * [sweep.wall_offset, sweep.wall_stiffness]
        normal = RollPitchYaw(wall.rpy).ToRotationMatrix().matrix()[:, 0]
        wall.position = [float(v) for v in np.add(wall.position, offset * normal)]
        wall.stiffness = float(wall.stiffness * (1.0 + factor))
        offsets.append(float(offset))
        factors.append(float(1.0 + factor))
    return {"wall_offsets_m": offsets, "wall_stiffness_factors": factors}


def factor_columns(samples_parameters: list[dict]) -> dict:
    """The sampled quantities as named columns (one value per sample), for plots: each
    inertia factor ('link1 Ixx'), offset component and gain that varies across samples."""
    def column(key, i):
        return [p[key][i] if i < len(p.get(key) or []) else math.nan
                for p in samples_parameters]

    def width(key):
        return max((len(p.get(key) or []) for p in samples_parameters), default=0)

    bodies = ["base"] + [f"link{i}" for i in range(1, width("inertia_factors") // 4)]
    columns = {f"{body} {what} factor": column("inertia_factors", 4 * b + k)
               for b, body in enumerate(bodies)
               for k, what in enumerate(("mass", "Ixx", "Iyy", "Izz"))}
    for key, names in (("base_position_offset_m", [f"base {a} offset (m)" for a in "xyz"]),
                       ("base_rpy_offset_rad", [f"base {a} offset (rad)"
                                                for a in ("roll", "pitch", "yaw")]),
                       ("joint_offsets_rad", [f"joint {i + 1} offset (rad)"
                                              for i in range(width("joint_offsets_rad"))])):
        columns.update({name: column(key, i) for i, name in enumerate(names)})
    for key, what in (("wall_offsets_m", "offset (m)"),
                      ("wall_stiffness_factors", "stiffness factor")):
        columns.update({f"wall {i} {what}": column(key, i) for i in range(width(key))})
    for key, what in (("gains", "gain"), ("sensors", "sensors.")):
        for name in sorted({g for p in samples_parameters for g in p.get(key) or {}}):
            columns[f"{what}{'' if what.endswith('.') else ' '}{name}"] = [
                (p.get(key) or {}).get(name, math.nan) for p in samples_parameters]
    return {label: values for label, values in columns.items()
            if len({v for v in values if not math.isnan(v)}) > 1}
