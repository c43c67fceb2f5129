"""The typed Scenario (hardware_sim style) and its YAML loading.

(No `from __future__ import annotations` in modules of YAML dataclasses: Drake's
yaml_load_typed reads field types at run time.)

A scenario is read in two passes with Drake's ``yaml_load_typed``: the named scenario
from a file (by default the shipped ``scenarios/scenarios.yaml``), then override text.
"""


import copy
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from drake_aerial.control.compensation import CompensationConfig
from drake_aerial.control.config import INFINITE_OK, ControllerConfig
from drake_aerial.control.force_task import ForceTaskConfig
from drake_aerial.model.environment import EnvironmentConfig
from drake_aerial.model.joint_stops import JointStopConfig
from drake_aerial.model.file_platform import platform_from_file
from drake_aerial.model.model_file import ModelFile
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.rotors import FlatPlatformError, PlatformConfig
from drake_aerial.model.spec import (
    CustomModel, ModelSpec, ResolvedModel, ShippedModel, resolve_model)
from drake_aerial.model.uncertainty import UncertaintyConfig, inertial_factors
from drake_aerial.planning.drake_trajectories import (
    DrakeTrajectory, JointKnots, PoseKnots, checked_flat_output)
from drake_aerial.planning.limits import INFINITE_OK as PLAN_INFINITE_OK, PlanLimits
from drake_aerial.planning.trajectories import (
    JointReference, ScrewTrajectory, WaypointTrajectory)
from drake_aerial.sensing.config import SensorsConfig
from drake_aerial.systems.config import ActuatorConfig, DisturbanceConfig
from drake_aerial import bounds, yaml_input
from drake_aerial.loop.registry import check_features
from drake_aerial.scenario_files import load_named, named_entries
from drake_aerial.validation import (  # noqa: F401 - MAX_SEED: public here too
    MAX_SEED, BadInputError, check_fields, check_positive, drake_condition, drake_failure,
    one_line)

SCENARIOS_FILE = Path(__file__).resolve().parent / "scenarios" / "scenarios.yaml"
DEFAULT_SCENARIO_NAME = "paper"
#: The sections a default scenario has that may be null (off): YAML dumps omit a null
#: field, which a load would read as the default, so ``scenario_yaml`` writes them.
OPTIONAL_SECTIONS_ON_BY_DEFAULT = ("disturbance", "uncertainty")
#: More disturbance samples than this (duration / sample_interval) is surely a typo.
MAX_DISTURBANCE_SAMPLES = bounds.MAX_DISTURBANCE_SAMPLES


@dataclass
class Scenario:
    """A run's whole description. Every finite number in it is at most 1e9 in magnitude
    (bounds.MAX_MAGNITUDE: gains, masses, inertias beyond it overflow); the sizes it sets
    have the upper bounds of drake_aerial/bounds.py, checked by ``validate``."""
    # The model: a shipped model's name ("paper", "three_joint"), or !ShippedModel {name},
    # !CustomModel {the fields of AerialManipulatorParameters} or !ModelFile {file,
    # base_body, end_effector_frame, z1_perp, ...} (docs/user_guide.md, "A model file of
    # your own"; model_file.file is relative to the scenario file's folder).
    model: ModelSpec = "paper"
    # Former spellings of a !CustomModel and a !ModelFile `model`, still read: either one
    # replaces a `model` that is a shipped model's name.
    custom_model: typing.Optional[AerialManipulatorParameters] = None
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
    # into (39) and (27) as force_observer and torque_observer say (neither, the
    # default: the paper's law, the same diagram); their settings serve a force task
    # whose force_source is the observer too.
    compensation: CompensationConfig = field(default_factory=CompensationConfig)
    # Actuator lag and delay between the controller and the plant.
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)
    # A rotor-level platform realizing (F0, tau0): its rotors (position, thrust direction
    # in span(z1, z1_perp), spin, coefficients, thrust bounds, motor time constant), an
    # allocation and the motors in place of the actuators' lag on the base channels
    # (docs/user_guide.md, "A rotor platform"). None (the default): the ideal wrench.
    platform: typing.Optional[PlatformConfig] = None
    # Random forces and torques on the plant (the paper's, by default); null: none.
    disturbance: typing.Optional[DisturbanceConfig] = field(
        default_factory=DisturbanceConfig)
    # Spring-damper stops at the model file's joint limits (drake_aerial/model/
    # joint_stops.py). Null (the default): none, the limits are only reported.
    joint_stops: typing.Optional[JointStopConfig] = None
    # A force task on a surface (drake_aerial/control/force_task.py): the phases approach,
    # press, slide, retreat (their pose reference replaces `trajectory` unless
    # pose_from_phases is false) and the normal force loop (systems/force_loop.py)
    # between the flat-output source and the flatness inverse. None (the default): no
    # force loop, the same diagram.
    force_task: typing.Optional[ForceTaskConfig] = None
    # A world to touch: walls, pipes and a tool on the end effector with a wrist force
    # sensor (drake_aerial/model/environment.py). Empty by default: nothing added.
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    # The controller flies on what it can measure: an IMU on the base, motion capture of
    # the base pose and joint encoders (each its rate, noise and latency), fused by a
    # state estimator whose estimate every law and observer reads in place of the true
    # state (drake_aerial/loop/sensing.py; docs/user_guide.md, "Sensors"). Its imu,
    # joint_encoders and estimator are needed, pose_sensor null is dead reckoning. Null
    # (the default): the laws read the plant's true state, the same diagram.
    sensors: typing.Optional[SensorsConfig] = None
    # Errors of the controller's model (masses and inertias; the paper's 20 %, by
    # default); null: the controller's model is exact.
    uncertainty: typing.Optional[UncertaintyConfig] = field(
        default_factory=UncertaintyConfig)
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

    def model_spec(self):
        """The model as one ModelSpec: ``model``, or the former key custom_model or
        model_file that replaces a shipped model's name."""
        former = [name for name in ("custom_model", "model_file")
                  if getattr(self, name) is not None]
        if len(former) == 2:
            raise BadInputError("give model_file or custom_model, not both")
        if not former:
            return self.model
        if not isinstance(self.model, str):
            raise BadInputError(f"give model: !{type(self.model).__name__} or {former[0]}, "
                                "not both")
        return getattr(self, former[0])

    def initial_rotation(self) -> np.ndarray:
        return RollPitchYaw(self.initial_base_rpy).ToRotationMatrix().matrix()

    def validate(self) -> "Scenario":
        """Raises BadInputError naming the first bad field; numpy scalars and arrays are
        converted in place to the Python numbers and lists of the schema."""
        self._validated()
        return self

    def _validated(self) -> tuple:
        """validate(), returning what ``_resolved`` does. A failed internal condition of
        Drake (pydrake raises it as SystemExit, no exit of the caller's) on the way is a
        BadInputError: validation only reads the input, so the input caused it."""
        try:
            return self._resolved()
        except SystemExit as error:
            failure = drake_failure(error)
            if failure is None:
                raise
            raise BadInputError(f"Drake refused the scenario: {drake_condition(failure)}"
                                ) from None

    def _resolved(self) -> tuple:
        """The checks of validate(), returning (the resolved model, the platform with its
        rotors read from the model file's rotor links if it names them, the scenario with
        its robot's own defaults filled in (itself when it takes none), their notes)."""
        check_fields(self, infinite_ok=INFINITE_OK | PLAN_INFINITE_OK)
        self._read_former_spellings()
        _check_simulator_config(self.simulator_config)
        model = resolve_model(self.model_spec())
        filled, notes = _with_robot_defaults(self, model)
        return model, filled._checked_against(model), filled, notes

    def _read_former_spellings(self) -> None:
        """The former spellings of off, in place, as the one: a section that is off is
        null (``enabled: false``), so is a part set by one number
        (``controller.lag_compensation_lead``: 0), and a lag or a delay that is none is
        0 (``lag_enabled``, ``delay_enabled: false``) (docs/user_guide.md, "Saying
        off")."""
        for name in OPTIONAL_SECTIONS_ON_BY_DEFAULT + ("joint_stops",):
            section = getattr(self, name)
            if section is not None and not section.enabled:
                setattr(self, name, None)
        self.actuators.read_former_spellings()
        self.controller.read_former_spellings()

    def _checked_against(self, model: ResolvedModel):
        """The checks of validate() that need the model; returns the platform."""
        n = model.parameters.n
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
                                f"{model.description} needs n - 1 = {n - 1} (or one for all)")
        # Each feature's own checks against the rest (drake_aerial.loop: its module).
        check_features(self, model)
        flat_output(self, n)  # the trajectory and the joint references, over the run
        if len(self.initial_joints) != n:
            raise BadInputError(f"initial_joints has {len(self.initial_joints)} entries; "
                                f"{model.description} needs n = {n}")
        self.controller.validate(n)
        self.actuators.validate()
        platform = self.platform
        if platform is not None:
            z1, z1_perp = model.parameters.z1, model.parameters.z1_perp
            platform = platform_from_file(platform, model.loaded, z1, z1_perp)
            platform.validate(z1, z1_perp)
        if self.actuators.has_delay and self.controller.control_period <= 0:
            raise BadInputError(f"actuators.delay={self.actuators.delay!r} needs "
                                "controller.control_period > 0 (the delay is whole control "
                                "periods; 0: none)")
        if self.uncertainty is not None:
            self.uncertainty.validate(n)
        self.plan_limits.validate(n, None if platform is None else np.subtract(
            *platform.thrust_bounds()[::-1]))
        for name in ("initial_base_position", "initial_base_rpy",
                     "initial_base_angular_velocity"):
            if len(getattr(self, name)) != 3:
                raise BadInputError(f"{name}={getattr(self, name)!r} must be a 3-vector")
        return platform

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
        if actuators.has_delay and period > 0 and (
                actuators.delay / period > bounds.MAX_DELAY_STEPS):
            raise BadInputError(
                f"actuators.delay={actuators.delay!r} is {actuators.delay / period:.3g} control "
                f"periods of {period!r} s, more than {bounds.MAX_DELAY_STEPS}")


def joint_reference_list(scenario: Scenario, n: int) -> list:
    """The n - 1 references of joints 2..n (a single entry serves every joint)."""
    if len(scenario.joint_references) == 1:
        return list(scenario.joint_references) * (n - 1)
    return list(scenario.joint_references)


def flat_output(scenario: Scenario, n: int, trajectory=None, joint_references=None) -> tuple:
    """The pose trajectory and the n - 1 joint references to track, checked: the
    scenario's own (a force task's phases when they give the pose), or the given ones
    (any Drake pose trajectory, e.g. a PiecewisePose, and JointReference or Drake
    Trajectory references)."""
    if trajectory is None:
        trajectory = scenario.trajectory
        if scenario.force_task is not None and scenario.force_task.pose_from_phases:
            trajectory = scenario.force_task.pose_trajectory()
    return checked_flat_output(
        trajectory,
        joint_reference_list(scenario, n) if joint_references is None else joint_references,
        n - 1, scenario.duration)


@dataclass(frozen=True)
class ResolvedScenario:
    """What a scenario derives, built once by ``resolve`` and passed down: the frozen
    scenario itself, its model, the true and the controller's parameters, the flat
    output to track and the start. Nothing below reads the Scenario to derive these
    again."""
    #: A validated copy of the scenario, taken when it was resolved.
    scenario: Scenario
    model: ResolvedModel
    #: The controller's model: every mass and principal inertia of ``parameters``
    #: scaled by ``inertia_factors`` (drawn from the scenario's seed).
    controller_parameters: AerialManipulatorParameters
    inertia_factors: list
    #: The pose trajectory and the n - 1 joint references to track (checked).
    pose_trajectory: object
    joint_references: list
    #: The base attitude R_WB at t = 0.
    initial_rotation: np.ndarray
    #: The rotor platform (its rotors read from the model file's rotor links when it
    #: names them); None: the ideal wrench.
    platform: typing.Optional[PlatformConfig]
    #: The scenario as given (``scenario`` is it with a robot's own defaults filled in).
    source: typing.Optional[Scenario] = None
    #: One line per default taken from the robot (control.robot_defaults).
    default_notes: tuple = ()

    @property
    def flat_output(self) -> tuple:
        """(pose_trajectory, joint_references)."""
        return self.pose_trajectory, self.joint_references

    @property
    def parameters(self) -> AerialManipulatorParameters:
        """The true (plant) parameters."""
        return self.model.parameters

    @property
    def n(self) -> int:
        return self.model.parameters.n

    @property
    def names(self):
        """The names of the base, the chain and the end-effector frame in the plant."""
        return self.model.names

    @property
    def joint_limits(self) -> tuple:
        """The chain joints' position limits (a model file's; none for a generated
        model, whose joints are continuous)."""
        return self.model.joint_limits

    @property
    def p_BC(self) -> typing.Optional[np.ndarray]:
        """The controller's base frame C in the plant's base-body frame B (a model file
        whose base frame is off the base COM, or whose joint 1 misses it:
        model.base_frame); None when C is B."""
        loaded = self.model.loaded
        if loaded is None or not any(x != 0.0 for x in loaded.p_BC):
            return None
        return np.array(loaded.p_BC, dtype=float)

    def notes(self) -> list[str]:
        """One line per change the run makes to the user's model (a model file's lumped
        bodies, welded joints, left-out geometry, damping, base frame), for the commands'
        summaries."""
        loaded = self.model.loaded
        if loaded is None:
            return []
        return (loaded.notes(contact=self.scenario.environment.enabled)
                + list(self.default_notes))


#: The controller's gains: a model-file scenario that gives none of them flies its
#: robot's own defaults (control.robot_defaults).
GAIN_FIELDS = ("kp", "kv", "ki", "k_xi", "k_omega", "k_r", "k_rdot", "ki_r")


def given_fields(scenario: Scenario) -> typing.Optional[frozenset]:
    """The dotted paths of the fields the scenario's YAML gave (load_scenario records
    them); None for a scenario built in Python (then everything counts as given)."""
    return getattr(scenario, "_given", None)


def _with_robot_defaults(scenario: Scenario, model: ResolvedModel) -> tuple:
    """(scenario, notes): a model-file scenario whose YAML gives no gains with its
    robot's own defaults filled in (control.robot_defaults); any other as it is."""
    given = given_fields(scenario)
    if model.loaded is None or given is None or any(
            f"controller.{name}" in given for name in GAIN_FIELDS):
        return scenario, ()
    from drake_aerial.control.robot_defaults import robot_defaults
    reference = load_scenario(scenario_name=DEFAULT_SCENARIO_NAME).controller
    for path in given:  # the scenario's own controller settings over the paper's
        if path.startswith("controller.") and path.count(".") == 1:
            name = path.split(".")[1]
            setattr(reference, name, copy.deepcopy(getattr(scenario.controller, name)))
    loaded = model.loaded
    try:
        defaults = robot_defaults(
            model.parameters, joint_limits=model.joint_limits,
            p_BC=np.array(loaded.p_BC, float), reference_config=reference,
            trajectory=scenario.trajectory, joint_references=scenario.joint_references,
            R_WB=scenario.initial_rotation(), p_WB=scenario.initial_base_position,
            initial_joints=scenario.initial_joints, given=given)
    except BadInputError as error:  # e.g. a model far from the paper's: gains past bounds
        raise BadInputError(f"no gains given: the robot's own defaults (the paper's scaled "
                            f"to this model, its screw and start): {error}") from None
    filled = copy.deepcopy(scenario)
    filled._given = None  # its fields are all given now
    for name in ("controller", "trajectory", "joint_references", "initial_base_position",
                 "initial_base_rpy", "initial_joints"):
        if getattr(defaults, name) is not None:
            setattr(filled, name, getattr(defaults, name))
    # How the controller is built is the scenario's, given or set, never a default.
    filled.controller.implementation = scenario.controller.implementation
    return filled, defaults.notes


def with_robot_defaults(scenario: Scenario) -> Scenario:
    """The scenario with its robot's own defaults filled in (validated): what a run of it
    flies, as fields (a sweep's samples carry them); itself for every other scenario."""
    return scenario._validated()[2]


def resolve(scenario: Scenario, *, trajectory=None, joint_references=None
            ) -> ResolvedScenario:
    """Validates ``scenario`` and derives, once, what the run reads of it; ``trajectory``
    and ``joint_references`` replace the scenario's own (``flat_output``). A model-file
    scenario whose YAML gives no gains takes its robot's own defaults
    (``_with_robot_defaults``)."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"resolve needs a Scenario (see load_scenario), got "
                        f"{type(scenario).__name__}")
    model, platform, filled, notes = scenario._validated()
    source = copy.deepcopy(scenario)  # frozen: what the run is built from
    scenario = copy.deepcopy(filled)
    parameters = model.parameters
    pose_trajectory, references = flat_output(scenario, parameters.n, trajectory,
                                              joint_references)
    factors = inertial_factors(scenario.uncertainty, parameters, scenario.random_seed)
    return ResolvedScenario(
        scenario=scenario, model=model, controller_parameters=parameters.scaled(factors),
        inertia_factors=factors, pose_trajectory=pose_trajectory,
        joint_references=list(references), initial_rotation=scenario.initial_rotation(),
        platform=copy.deepcopy(platform), source=source, default_notes=tuple(notes))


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
    given: set = set()
    scenario = load_named(Scenario, "scenario", SCENARIOS_FILE if filename is None
                          else filename, scenario_name or DEFAULT_SCENARIO_NAME,
                          scenario_text, given_out=given)
    scenario._given = frozenset(given)  # given_fields: what the YAML gave
    try:
        return scenario.validate()
    except FlatPlatformError as flat:  # `plan` says what the scenario asks of it
        flat.scenario = scenario
        raise


def scenario_yaml(scenario: Scenario, child_name: str | None = None) -> str:
    """Drake's YAML of ``scenario`` (under ``child_name``), which loads back as it: a
    section a default scenario has but this one does not (OPTIONAL_SECTIONS_ON_BY_DEFAULT)
    is written ``null``, where Drake's dump leaves a null field out and a load of that
    would take the default."""
    text = yaml_dump_typed(scenario, child_name=child_name)
    indent = "" if child_name is None else "  "
    nulls = "".join(f"{indent}{name}: null\n" for name in OPTIONAL_SECTIONS_ON_BY_DEFAULT
                    if getattr(scenario, name) is None)
    return text + nulls


def scenario_names(filename: str | Path | None = None) -> list[str]:
    """The scenario names (top-level keys) of a scenarios file (or of a sweeps file)."""
    filename = Path(SCENARIOS_FILE if filename is None else filename)
    text = yaml_input.read_text(filename, "scenario file")
    return list(named_entries(yaml_input.parse(text, str(filename)), filename))



__all__ = ["Scenario", "ResolvedScenario", "resolve", "with_robot_defaults", "load_scenario", "load_named",
           "scenario_names", "scenario_yaml", "SCENARIOS_FILE", "ShippedModel", "CustomModel", "ModelFile"]
