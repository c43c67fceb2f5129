"""The upper bounds of every size a user's input sets, checked before any work.

Each keeps one input from allocating more than about 1 GB, or from running for hours on a
typo; each is checked where the input is validated (Scenario.validate, the YAML reader,
the command line), with a one-line error that names the field or flag. No imports: the
command line reads these before loading Drake.
"""

# ----- YAML input (drake_aerial.yaml_input) ---------------------------------------------
#: Bytes of a YAML file (--scenario_file, --sweep_file, a knots_file) or of an inline
#: text (--scenario_text, --sweep_text): Drake's loader (pure-Python PyYAML) reads about
#: 1 MB in seconds.
MAX_INPUT_BYTES = 1024 * 1024
#: Nesting depth of a YAML document (mappings and lists inside each other).
MAX_YAML_DEPTH = 64
#: Nodes of a YAML document with every alias expanded (as often as it is used).
MAX_YAML_NODES = 200_000

# ----- a scenario (drake_aerial.scenario.Scenario.validate) -----------------------------
#: The largest magnitude of any finite number of a scenario (gains, masses, inertias,
#: limits, ...; SI units): beyond it products overflow double precision within a step.
MAX_MAGNITUDE = 1e9
#: The smallest mass (kg) and principal moment of inertia (kg m^2) of a body of a model.
MIN_MASS = 1e-6
MIN_INERTIA = 1e-12
#: Simulated time (s) of a run or a plan.
MAX_DURATION = 1e5
#: Logged samples of a run: duration / log_period (about 1 KB each, a few copies of them
#: are made on the way to log.npz).
MAX_LOG_SAMPLES = 200_000
#: Samples of `plan`: duration / plan_time_step (or / --time_step); about 2 ms of CPU
#: each, without progress: a minute.
MAX_PLAN_SAMPLES = 25_000
#: Control ticks of a run: duration / controller.control_period.
MAX_CONTROL_TICKS = 2**27
#: Integrator steps a run takes at least: duration / simulator_config.max_step_size.
MAX_STEPS = 2**30
#: Periods of the actuator delay line: actuators.delay / controller.control_period.
MAX_DELAY_STEPS = 4096
#: The least wall-clock time a paced run takes: duration / target_realtime_rate (s).
MAX_PACED_WALL_TIME = 86_400.0
#: Disturbance samples of a run: duration / disturbance.sample_interval.
MAX_DISTURBANCE_SAMPLES = 10**7
#: Rotors of a platform (platform.rotors): the allocation of N >= 7 rotors runs an
#: active-set projection over 2 N bounds at every control tick.
MAX_ROTORS = 32

# ----- a sweep (the command line) -------------------------------------------------------
#: Samples of a sweep: --samples, or the seeds of --seeds. Every sample is drawn and
#: written out as YAML before the first runs (about 12 ms of CPU each): 5,000 take a
#: minute.
MAX_SWEEP_SAMPLES = 5_000
#: Gains a sweep samples (sweep.gains; a controller has about 20 settings). A grid's
#: values are at most MAX_SWEEP_SAMPLES per gain; the product of the grids is never
#: built (sample i takes entry i mod G).
MAX_SWEEP_GAINS = 64
#: Sensor factors a sweep sets (sweep.sensors; a scenario's sensors have about 40
#: numeric fields). A factor's values are at most MAX_SWEEP_SAMPLES.
MAX_SWEEP_SENSOR_FACTORS = 64

# ----- counts of a scenario and of a model file (checked before any work) ---------------
#: Joints of the arm (n): of a custom_model, or of a model file's chain. The controller's
#: kernels grow as n^2 to n^3 at every control tick; real arms have up to 7 or 8.
MAX_JOINTS = 16
#: Walls and pipes of environment (each a collision geometry that every integrator step
#: queries against the robot's).
MAX_WALLS = 100
MAX_PIPES = 100
#: Waypoints (knots) of a trajectory: WaypointTrajectory.times, PoseKnots.times,
#: JointKnots.times.
MAX_WAYPOINTS = 2_000
#: Bytes of a model file (URDF, SDFormat, xacro) and of each file it includes: read
#: whole and parsed twice (an XML pass, then Drake's parser).
MAX_MODEL_FILE_BYTES = 16 * 1024 * 1024
#: Bodies (links), joints and geometries (visual and collision) of a model file, its
#: includes counted: each is a body of Drake's plant, a joint of its tree or a geometry
#: of its SceneGraph, built and drawn even when welded or left out of the controller.
MAX_MODEL_BODIES = 256
MAX_MODEL_JOINTS = 256
MAX_MODEL_GEOMETRIES = 2_048
#: Nesting depth of a model file's XML elements (URDF nests 5 deep, SDFormat about 8).
MAX_MODEL_XML_DEPTH = 64
#: Files an SDFormat model file includes, each include counted (nested ones too).
MAX_MODEL_INCLUDES = 64
#: Folders looked through for package.xml files under a model_file.package_paths
#: folder that is not itself a package (Drake's PackageMap.PopulateFromFolder would
#: crawl a whole file system).
MAX_PACKAGE_FOLDERS = 10_000
#: model_file.package_paths folders (each looked through up to MAX_PACKAGE_FOLDERS).
MAX_PACKAGE_PATHS = 64

#: The list fields the bounds above cap ("Class.field": the bound's name), checked as
#: the YAML is read (before Drake's loader builds an entry of them) and by
#: validation.check_fields (a scenario built in Python), before any entry is looked at.
LIST_BOUNDS = {
    "EnvironmentConfig.walls": "MAX_WALLS",
    "EnvironmentConfig.pipes": "MAX_PIPES",
    "AerialManipulatorParameters.links": "MAX_JOINTS",
    "Scenario.initial_joints": "MAX_JOINTS",
    "Scenario.joint_references": "MAX_JOINTS",
    "WaypointTrajectory.times": "MAX_WAYPOINTS",
    "WaypointTrajectory.positions": "MAX_WAYPOINTS",
    "WaypointTrajectory.rpy": "MAX_WAYPOINTS",
    "PoseKnots.times": "MAX_WAYPOINTS",
    "PoseKnots.positions": "MAX_WAYPOINTS",
    "PoseKnots.position_derivatives": "MAX_WAYPOINTS",
    "PoseKnots.rpy": "MAX_WAYPOINTS",
    "PoseKnots.quaternions": "MAX_WAYPOINTS",
    "PoseKnots.quaternion_derivatives": "MAX_WAYPOINTS",
    "JointKnots.times": "MAX_WAYPOINTS",
    "JointKnots.values": "MAX_WAYPOINTS",
    "JointKnots.derivatives": "MAX_WAYPOINTS",
    "ModelFile.package_paths": "MAX_PACKAGE_PATHS",
    "Sweep.gains": "MAX_SWEEP_GAINS",
    # A grid of more values than samples is never run through (--samples, --seeds).
    "GainSampling.values": "MAX_SWEEP_SAMPLES",
    "Sweep.sensors": "MAX_SWEEP_SENSOR_FACTORS",
    "SensorSampling.values": "MAX_SWEEP_SAMPLES",
    "PlatformConfig.rotors": "MAX_ROTORS",
    "PlatformConfig.rotor_links": "MAX_ROTORS",
    "PlatformConfig.rotor_spins": "MAX_ROTORS",
}


def list_bound(owner: str, field: str) -> tuple[str, int] | None:
    """(the bound's name, its value) of the list field ``owner.field``, else None."""
    name = LIST_BOUNDS.get(f"{owner}.{field}")
    return None if name is None else (name, globals()[name])
