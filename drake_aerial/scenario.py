"""The typed Scenario (hardware_sim style) and its YAML loading.

(No `from __future__ import annotations` in modules of YAML dataclasses: Drake's
yaml_load_typed reads field types at run time.)

A scenario is read in two passes with Drake's ``yaml_load_typed``: the named scenario
from a file (by default the shipped ``scenarios/scenarios.yaml``), then override text.
"""


import contextlib
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from drake_aerial.control.compensation import CompensationConfig
from drake_aerial.control.config import INFINITE_OK, ControllerConfig
from drake_aerial.control.force_task import ForceTaskConfig
from drake_aerial.model.environment import EnvironmentConfig
from drake_aerial.model.joint_stops import JointStopConfig
from drake_aerial.model.model_file import LoadedModel, ModelFile, load_model_file
from drake_aerial.model.parameters import SHIPPED_MODELS, AerialManipulatorParameters
from drake_aerial.model.plant import ModelNames, shipped_model_url
from drake_aerial.model.rotors import PlatformConfig
from drake_aerial.model.uncertainty import UncertaintyConfig
from drake_aerial.planning.drake_trajectories import (
    DrakeTrajectory, JointKnots, PoseKnots, checked_flat_output)
from drake_aerial.planning.limits import INFINITE_OK as PLAN_INFINITE_OK, PlanLimits
from drake_aerial.planning.trajectories import (
    JointReference, ScrewTrajectory, WaypointTrajectory)
from drake_aerial.systems.config import ActuatorConfig, DisturbanceConfig
from drake_aerial import bounds, yaml_input
from drake_aerial.validation import (  # noqa: F401 - MAX_SEED: public here too
    MAX_SEED, BadInputError, check_fields, check_positive, one_line)

SCENARIOS_FILE = Path(__file__).resolve().parent / "scenarios" / "scenarios.yaml"
DEFAULT_SCENARIO_NAME = "paper"
#: More disturbance samples than this (duration / sample_interval) is surely a typo.
MAX_DISTURBANCE_SAMPLES = bounds.MAX_DISTURBANCE_SAMPLES


@dataclass
class Scenario:
    """A run's whole description. Every finite number in it is at most 1e9 in magnitude
    (bounds.MAX_MAGNITUDE: gains, masses, inertias beyond it overflow); the sizes it sets
    have the upper bounds of drake_aerial/bounds.py, checked by ``validate``."""
    # Name of a shipped model (drake_aerial/models/NAME.sdf): "paper" or "three_joint";
    # custom_model or model_file, when given, replaces it.
    model: str = "paper"
    # A model of your own, replacing `model` when given (parsed from generated SDFormat).
    custom_model: typing.Optional[AerialManipulatorParameters] = None
    # A URDF or SDFormat file of your platform, replacing `model` when given: file (a
    # path relative to the scenario file, an absolute path or package://), base_body,
    # end_effector_frame and z1_perp (docs/user_guide.md, "A model file of your own").
    model_file: typing.Optional[ModelFile] = None
    # The desired end-effector pose h_t,d(t): !ScrewTrajectory, !WaypointTrajectory or
    # !PoseKnots (knots made into Drake trajectories; !DrakeTrajectory is its former name,
    # still read). From Python, any Drake pose trajectory can be given to build_diagram /
    # compute_plan instead.
    trajectory: typing.Union[ScrewTrajectory, WaypointTrajectory, PoseKnots,
                             DrakeTrajectory] = field(default_factory=ScrewTrajectory)
    # References r2,d..rn,d (rad): one per joint after the first, or one for all of them;
    # each a JointReference (a sinusoid about a value) or a !JointKnots spline.
    joint_references: list[typing.Union[JointReference, JointKnots]] = field(
        default_factory=lambda: [JointReference(value=0.2)])
    # Initial base origin p_WB (m) and attitude as roll-pitch-yaw (rad), paper section IV.
    initial_base_position: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])
    initial_base_rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Initial joints r1..rn (rad).
    initial_joints: list[float] = field(default_factory=lambda: [-0.5, 0.5])
    # Initial base angular velocity w_WB_B (rad/s, base frame); base and joints otherwise
    # start at rest.
    initial_base_angular_velocity: list[float] = field(
        default_factory=lambda: [0.0, 0.0, 0.0])
    # The cascade controller's gains, hysteresis and rate.
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    # Estimation and compensation beyond the paper's law (its Remark 8): momentum
    # observers of the external force on the COM and on the shape system, fed forward
    # into (39) and (27). Everything off (the default): the paper's law, the same diagram.
    compensation: CompensationConfig = field(default_factory=CompensationConfig)
    # Actuator lag and delay between the controller and the plant.
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)
    # A rotor-level platform realizing (F0, tau0): its rotors (position, thrust direction
    # in span(z1, z1_perp), spin, coefficients, thrust bounds, motor time constant), an
    # allocation and the motors in place of the actuators' lag on the base channels
    # (docs/user_guide.md, "A rotor platform"). None (the default): the ideal wrench.
    platform: typing.Optional[PlatformConfig] = None
    # Random forces and torques on the plant.
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    # Spring-damper stops at the model file's joint limits (drake_aerial/model/
    # joint_stops.py): off by default, when the limits are only reported.
    joint_stops: JointStopConfig = field(default_factory=JointStopConfig)
    # A force task on a surface (drake_aerial/control/force_task.py): the phases approach,
    # press, slide, retreat (their pose reference replaces `trajectory` unless
    # pose_from_phases is false) and the normal force loop (systems/force_loop.py)
    # between the flat-output source and the flatness inverse. None (the default): no
    # force loop, the same diagram.
    force_task: typing.Optional[ForceTaskConfig] = None
    # A world to touch: walls, pipes and a tool on the end effector with a wrist force
    # sensor (drake_aerial/model/environment.py). Empty by default: nothing added.
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    # Errors of the controller's model (masses and inertias).
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    # Start of the window over which RMS and max errors are reported (s); the window
    # ends at `duration`.
    metrics_window_start: float = 3.0
    # Sample interval of the logged time series (s): at most 200,000 samples
    # (duration / log_period <= bounds.MAX_LOG_SAMPLES).
    log_period: float = 0.01
    # Length of the run and of the plan (s), at most 1e5 s (bounds.MAX_DURATION). The run
    # also takes at most 2^27 control ticks (duration / controller.control_period) and
    # 2^30 steps (duration / simulator_config.max_step_size); the actuator delay at most
    # 4096 control periods (drake_aerial/bounds.py; docs/design.md section 13).
    duration: float = 10.0
    # Sample interval of `drake-aerial plan` (s): at most 25,000 samples over duration.
    plan_time_step: float = 0.01
    # Margins and input limits that `drake-aerial plan --optimize` keeps the reference
    # within (drake_aerial/planning/limits.py).
    plan_limits: PlanLimits = field(default_factory=PlanLimits)
    # Drake's simulator settings (integrator, accuracy, real-time rate). By default
    # fixed-step RK3, one step per 1024 Hz control tick (cut at the other events): within
    # 1e-4 relative of an RK3 run at accuracy 1e-8 on every metric (tests/test_accuracy.py).
    # `accuracy` then only sets the witness functions' isolation window. A
    # target_realtime_rate > 0 may pace the run to at most a day of wall-clock time.
    simulator_config: SimulatorConfig = field(default_factory=lambda: SimulatorConfig(
        integration_scheme="runge_kutta3", use_error_control=False,
        max_step_size=1.0 / 1024.0, accuracy=1e-6, target_realtime_rate=0.0,
        publish_every_time_step=False))
    # Seed of every random quantity of a run.
    random_seed: int = 0

    def parameters(self) -> AerialManipulatorParameters:
        """The true (plant) parameters: the model file's or the custom model's, else the
        named shipped one's."""
        if self.model_file is not None:
            if self.custom_model is not None:
                raise BadInputError("give model_file or custom_model, not both")
            return self.loaded_model().parameters
        if self.custom_model is not None:
            return self.custom_model.validate()
        if self.model not in SHIPPED_MODELS:
            raise BadInputError(f"model={self.model!r} is not a shipped model "
                                f"({', '.join(sorted(SHIPPED_MODELS))})")
        return SHIPPED_MODELS[self.model]()

    def model_url(self) -> typing.Optional[str]:
        """The shipped model's package:// URL; None for a custom model and for a model
        file (whose plant ``build_diagram`` parses from ``loaded_model()``; the
        controllers' models are generated from its parameters)."""
        if self.custom_model is not None or self.model_file is not None:
            return None
        return shipped_model_url(self.model)

    def loaded_model(self) -> typing.Optional[LoadedModel]:
        """The checked model file (None without one)."""
        return None if self.model_file is None else load_model_file(self.model_file)

    def joint_limits(self) -> tuple:
        """The chain joints' position limits: the model file's JointLimit entries (joint 1
        first); none for a generated model (its joints are continuous)."""
        loaded = self.loaded_model()
        return () if loaded is None else loaded.joint_limits

    def model_names(self) -> ModelNames:
        """The names of the base, the chain and the end-effector frame in the plant."""
        loaded = self.loaded_model()
        return (ModelNames.generated(self.parameters().n) if loaded is None
                else loaded.names)

    def model_description(self) -> str:
        if self.model_file is not None:
            return f"model_file {Path(self.model_file.file).name!r}"
        return "custom_model" if self.custom_model is not None else f"model {self.model!r}"

    def initial_rotation(self) -> np.ndarray:
        return RollPitchYaw(self.initial_base_rpy).ToRotationMatrix().matrix()

    def joint_reference_list(self, n: int) -> list[JointReference]:
        """The n - 1 references of joints 2..n (a single entry serves every joint)."""
        if len(self.joint_references) == 1:
            return list(self.joint_references) * (n - 1)
        return list(self.joint_references)

    def flat_output(self, trajectory=None, joint_references=None) -> tuple:
        """The pose trajectory and the n - 1 joint references to track, checked: the
        scenario's own, or the given ones (any Drake pose trajectory, e.g. a PiecewisePose,
        and JointReference or Drake Trajectory references)."""
        n = self.parameters().n
        if trajectory is None:
            trajectory = self.trajectory
            if self.force_task is not None and self.force_task.pose_from_phases:
                trajectory = self.force_task.pose_trajectory()
        return checked_flat_output(
            trajectory,
            self.joint_reference_list(n) if joint_references is None else joint_references,
            n - 1, self.duration)

    def validate(self) -> "Scenario":
        """Raises BadInputError naming the first bad field; numpy scalars and arrays are
        converted in place to the Python numbers and lists of the schema."""
        check_fields(self, infinite_ok=INFINITE_OK | PLAN_INFINITE_OK)
        _check_simulator_config(self.simulator_config)
        n = self.parameters().n
        check_positive("duration", self.duration)
        check_positive("plan_time_step", self.plan_time_step)
        check_positive("log_period", self.log_period)
        self._check_sizes()
        if not self.metrics_window_start >= 0:
            raise BadInputError(f"metrics_window_start={self.metrics_window_start!r} must be "
                                ">= 0")
        if not 0 <= self.random_seed <= MAX_SEED:
            raise BadInputError(f"random_seed={self.random_seed!r} must be in [0, 2^32 - 1]")
        if len(self.joint_references) not in (n - 1, 1):
            raise BadInputError(f"joint_references has {len(self.joint_references)} entries; "
                                f"{self.model_description()} needs n - 1 = {n - 1} (or one for all)")
        if self.force_task is not None:
            self.force_task.validate()
            if not self.controller.control_period > 0:
                raise BadInputError("force_task needs controller.control_period > 0 (the "
                                    "force loop samples the force at the control tick)")
            if self.force_task.desired_force > 0 and self.environment.tool is None:
                raise BadInputError("force_task.desired_force > 0 needs environment.tool (the "
                                    "wrist sensor that reads the contact force)")
            if self.force_task.force_source == "observer":
                self._validate_observer_force_source()
        self.flat_output()  # the trajectory and the joint references, over the run
        if len(self.initial_joints) != n:
            raise BadInputError(f"initial_joints has {len(self.initial_joints)} entries; "
                                f"{self.model_description()} needs n = {n}")
        self.controller.validate(n)
        self.compensation.validate(self.controller.control_period)
        self.actuators.validate()
        if self.platform is not None:
            parameters = self.parameters()
            self.platform.validate(parameters.z1, parameters.z1_perp)
        if self.actuators.delay_enabled and self.controller.control_period <= 0:
            raise BadInputError("actuators.delay_enabled needs controller.control_period > 0 "
                                "(the delay is whole control periods)")
        self.disturbance.validate(n)
        self.joint_stops.validate()
        if self.joint_stops.enabled and not any(
                limit.finite for limit in self.joint_limits()):
            raise BadInputError("joint_stops.enabled needs joints with limits: a model_file "
                                "whose chain has finite joint limits")
        if self.disturbance.enabled and (self.duration / self.disturbance.sample_interval
                                         > MAX_DISTURBANCE_SAMPLES):
            raise BadInputError(f"duration={self.duration!r} over disturbance.sample_interval="
                                f"{self.disturbance.sample_interval!r} needs more than "
                                f"{MAX_DISTURBANCE_SAMPLES:.0e} disturbance samples")
        self.uncertainty.validate(n)
        self.environment.validate()
        self.plan_limits.validate(n, None if self.platform is None else np.subtract(
            *self.platform.thrust_bounds()[::-1]))
        for name in ("initial_base_position", "initial_base_rpy",
                     "initial_base_angular_velocity"):
            if len(getattr(self, name)) != 3:
                raise BadInputError(f"{name}={getattr(self, name)!r} must be a 3-vector")
        return self


    def _validate_observer_force_source(self) -> None:
        """force_task.force_source = observer: the wrench_observer must be possible and
        its estimate must be able to hold the desired force."""
        task, compensation = self.force_task, self.compensation
        period = self.controller.control_period
        if not compensation.time_constant >= 4 * period:
            raise BadInputError(f"force_task.force_source=observer: compensation."
                                f"time_constant={compensation.time_constant!r} must be >= 4 "
                                f"control periods ({4 * period!r} s)")
        if not compensation.force_limit > task.desired_force:
            raise BadInputError(f"force_task.force_source=observer: compensation.force_limit="
                                f"{compensation.force_limit!r} must exceed force_task."
                                f"desired_force={task.desired_force!r} (the estimate is "
                                "clamped there)")

    def _check_sizes(self) -> None:
        """The bounds of drake_aerial.bounds on what the scenario's sizes cost."""
        duration = self.duration
        if duration > bounds.MAX_DURATION:
            raise BadInputError(f"duration={duration!r} is beyond {bounds.MAX_DURATION:g} s "
                                "(drake_aerial.bounds.MAX_DURATION)")
        config = self.simulator_config
        period = self.controller.control_period
        ratios = [
            ("log_period", self.log_period, "logged samples", bounds.MAX_LOG_SAMPLES),
            ("simulator_config.max_step_size", config.max_step_size, "integrator steps",
             bounds.MAX_STEPS)]
        if period > 0:
            ratios.append(("controller.control_period", period, "control ticks",
                           bounds.MAX_CONTROL_TICKS))
        for name, step, what, limit in ratios:
            if duration / step > limit:
                raise BadInputError(f"{name}={step!r} gives {duration / step:.3g} {what} "
                                    f"over duration={duration!r} s, more than {limit}")
        rate = config.target_realtime_rate
        if rate > 0 and duration / rate > bounds.MAX_PACED_WALL_TIME:
            raise BadInputError(
                f"simulator_config.target_realtime_rate={rate!r} paces duration={duration!r} "
                f"s to {duration / rate:.3g} s of wall-clock time, more than "
                f"{bounds.MAX_PACED_WALL_TIME:g} s (0: as fast as possible)")
        actuators = self.actuators
        if actuators.delay_enabled and period > 0 and (
                actuators.delay / period > bounds.MAX_DELAY_STEPS):
            raise BadInputError(
                f"actuators.delay={actuators.delay!r} is {actuators.delay / period:.3g} control "
                f"periods of {period!r} s, more than {bounds.MAX_DELAY_STEPS}")


def _check_simulator_config(config: SimulatorConfig) -> None:
    """Drake asserts on (or hangs at) these; name them first."""
    if not isinstance(config, SimulatorConfig):
        raise BadInputError(f"simulator_config must be a SimulatorConfig, got "
                            f"{type(config).__name__}")
    schemes = GetIntegrationSchemes()
    if config.integration_scheme not in schemes:
        raise BadInputError(f"simulator_config.integration_scheme="
                            f"{config.integration_scheme!r} is not one of "
                            f"{', '.join(schemes)}")
    check_positive("simulator_config.accuracy", config.accuracy)
    check_positive("simulator_config.max_step_size", config.max_step_size)
    rate = config.target_realtime_rate
    if not (math.isfinite(rate) and rate >= 0):
        raise BadInputError(f"simulator_config.target_realtime_rate={rate!r} must be a finite "
                            "value >= 0 (0: as fast as possible)")


def load_scenario(*, filename: str | Path | None = None, scenario_name: str | None = None,
                  scenario_text: str = "{}") -> Scenario:
    """Loads and validates a scenario; errors are one-line BadInputErrors. A relative
    ``trajectory.knots_file`` or ``model_file.file`` given in the file is relative to the
    file's folder (in ``scenario_text``, to the working folder)."""
    return load_named(Scenario, "scenario", SCENARIOS_FILE if filename is None else filename,
                      scenario_name or DEFAULT_SCENARIO_NAME, scenario_text).validate()


#: Fields that name a file, resolved relative to the folder of the YAML file that gives
#: them (an absolute path stays as it is).
FILE_FIELDS = ("trajectory.knots_file", "model_file.file")


def load_named(schema, kind: str, filename: str | Path, name: str, text: str = "{}"):
    """Drake's two passes for a typed config (a scenario, a sweep): the entry ``name`` of
    a YAML file, then ``text`` on top, each read strictly first (drake_aerial.yaml_input:
    size, nesting, aliases, duplicate keys, quoted numbers, unknown fields). Not
    validated; errors are one-line BadInputErrors naming ``kind``, the file and the
    line."""
    filename = Path(filename)
    if not filename.is_file():
        raise BadInputError(f"{kind} file {str(filename)!r} "
                            f"{'is not a regular file' if filename.exists() else 'does not exist'}")
    file_text = yaml_input.read_text(filename, f"{kind} file")
    root = _named_entries(yaml_input.parse(file_text, str(filename)), filename)
    if name not in root:
        raise BadInputError(f"no {kind} {name!r} in {filename} (it has: "
                            f"{', '.join(root)})")
    given = yaml_input.check_schema(root[name], schema, str(filename), path="")
    with _one_line_errors(f"{kind} {name!r} of {filename.name}"):
        result = yaml_load_typed(schema=schema, data=file_text, child_name=name,
                                 defaults=schema())
    _resolve_file_fields(result, given, filename.absolute().parent)
    source = f"{kind}_text"
    text = yaml_input.decode(text, source)
    node = yaml_input.parse(text, source)
    if node is None:
        return result
    yaml_input.check_schema(node, schema, source, document_root=True)
    with _one_line_errors(source):
        return yaml_load_typed(schema=schema, data=text, defaults=result)


def _named_entries(node, filename: Path) -> dict:
    """{name: node} of a file of named entries (keys starting with _ are private, as in
    Drake's loader: anchors and templates)."""
    if not isinstance(node, yaml.MappingNode):
        raise BadInputError(f"{filename} must map names to entries (it is not a mapping)")
    return {key.value: value for key, value in node.value
            if isinstance(key.value, str) and not key.value.startswith("_")}


def _resolve_file_fields(config, given: set, folder: Path) -> None:
    for path in FILE_FIELDS:
        if path not in given:
            continue
        *parents, last = path.split(".")
        owner = config
        for part in parents:
            owner = getattr(owner, part, None)
        value = getattr(owner, last, None)
        if (isinstance(value, str) and value and "://" not in value
                and not Path(value).is_absolute()):
            setattr(owner, last, str(folder / value))


@contextlib.contextmanager
def _one_line_errors(what: str):
    """Turns the YAML loader's errors (of several types) into one-line BadInputErrors."""
    try:
        yield
    except BadInputError:
        raise
    except Exception as e:  # noqa: BLE001 - yaml_load_typed raises many types
        raise BadInputError(f"bad {what}: {one_line(e)}") from None


def scenario_names(filename: str | Path | None = None) -> list[str]:
    """The scenario names (top-level keys) of a scenarios file (or of a sweeps file)."""
    filename = Path(SCENARIOS_FILE if filename is None else filename)
    text = yaml_input.read_text(filename, "scenario file")
    return list(_named_entries(yaml_input.parse(text, str(filename)), filename))


__all__ = ["Scenario", "load_scenario", "load_named", "scenario_names", "SCENARIOS_FILE"]
