"""build_diagram(scenario): the paper's Fig. 3 as one named Drake Diagram.

    flat_output_trajectory -> flatness_inverse -> controller (locked -> shape)
      -> [lag_compensator] -> actuators (delay, lag) -> input_mapping (+ disturbance)
      -> plant -> feedback

The lag compensator is there only when ``controller.lag_compensation_lead`` > 0.

The diagram's default context is the scenario's start: the plant's default positions are
the initial configuration, the compensator and actuator states default to the hover trim,
and the disturbance is drawn from the scenario's seed when the diagram is built. Drake's
MultibodyPlant has no default velocities, so a nonzero initial velocity
(``initial_base_angular_velocity``) is set by ``set_initial_velocities``, which
``simulate`` and ``make_simulator`` call.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource, Demultiplexer, LogVectorOutput, MatrixGain, Multiplexer)

from drake_aerial.control.layouts import estimate_layout
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.model.layouts import command_layout, disturbance_layout
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.rotors import WRENCH_SIZE
from drake_aerial.model.plant import StateLayout, add_plant_with_scene_graph, make_plant
from drake_aerial.planning.branches import reference_branches
from drake_aerial.planning.trajectories import evaluate_flat_output
from drake_aerial.scenario import ResolvedScenario, Scenario, resolve
from drake_aerial.simulation.divergence import within_bounds
from drake_aerial.systems.actuator_chain import ActuatorModel, add_actuator_chain
from drake_aerial.systems.base_frame import ControllerBaseFrame
from drake_aerial.systems.joint_stops import JointStops
from drake_aerial.systems.actuators import Actuators, first_order_lag
from drake_aerial.systems.disturbance import DisturbanceSource
from drake_aerial.systems.flatness_inverse import FlatnessInverse
from drake_aerial.systems.force_loop import ForceLoop
from drake_aerial.systems.input_mapping import InputMapping
from drake_aerial.systems.lag_compensator import set_trim
from drake_aerial.systems.locked_controller import LockedController
from drake_aerial.systems.rotors import (
    RotorAllocation, RotorInputMapping, make_allocator, motors)
from drake_aerial.systems.shape_controller import ShapeController
from drake_aerial.systems.trajectory_source import FlatOutputTrajectorySource
from drake_aerial.systems.wrench_observer import WrenchObserver
from drake_aerial.systems.wrist_sensor import ToolContactForce, ToolTip, WristSensor
from drake_aerial.validation import BadInputError

DIAGRAM_NAME = "aerial_manipulator_closed_loop"


class CascadeController(Diagram):
    """The paper's cascade: LockedController (39) feeding ShapeController (27), whose
    tick stops a diverged run (``simulation.divergence``).

    .. pydrake_system::

        name: CascadeController
        input_ports:
        - plant_state
        - y2_derivatives
        output_ports:
        - u
        - shape_diagnostics
        - F_d_derivatives

    With ``anti_windup`` (a rotor platform) the input ``allocation_status`` holds the
    locked law's integral while the allocation is outside the thrust envelope.
    """

    def __init__(self, *, controller_parameters, config, initial_phi, compensated=False,
                 anti_windup=False):
        super().__init__()
        builder = DiagramBuilder()
        self.locked = builder.AddNamedSystem("locked_controller", LockedController(
            controller_parameters=controller_parameters, config=config,
            compensated=compensated, anti_windup=anti_windup))
        self.shape = builder.AddNamedSystem("shape_controller", ShapeController(
            controller_parameters=controller_parameters, config=config,
            initial_phi=initial_phi, compensated=compensated, within_bounds=within_bounds))
        # With compensation both laws read the WrenchObserver's estimate (an input port
        # that exists only then).
        names = ("plant_state", "y2_derivatives") + (("wrench_estimate",) if compensated
                                                      else ())
        for name in names:
            builder.ExportInput(self.locked.GetInputPort(name), name)
            builder.ConnectInput(name, self.shape.GetInputPort(name))
        if anti_windup:
            builder.ExportInput(self.locked.GetInputPort("allocation_status"),
                                "allocation_status")
        builder.Connect(self.locked.GetOutputPort("F_d_derivatives"),
                        self.shape.GetInputPort("F_d_derivatives"))
        builder.ExportOutput(self.shape.GetOutputPort("u"), "u")
        builder.ExportOutput(self.shape.GetOutputPort("shape_diagnostics"), "shape_diagnostics")
        builder.ExportOutput(self.locked.GetOutputPort("F_d_derivatives"), "F_d_derivatives")
        builder.BuildInto(self)
        self.set_name("controller")


def initial_plant_state(resolved: ResolvedScenario) -> tuple[np.ndarray, np.ndarray]:
    """The plant's (q, v) at t = 0: base pose and joints at rest, but for the base's
    initial angular velocity."""
    scenario, R_WB = resolved.scenario, resolved.initial_rotation
    q = StateLayout.make_q(R_WB, scenario.initial_base_position, scenario.initial_joints)
    n = len(scenario.initial_joints)
    v = StateLayout.make_v(R_WB @ np.asarray(scenario.initial_base_angular_velocity, float),
                           np.zeros(3), np.zeros(n))
    return q, v


def hover_trim(controller_parameters: AerialManipulatorParameters, q) -> np.ndarray:
    """Hover trim at configuration q on the controller's model: F0 = the in-plane part of
    R0^T (m g e_z), and the torques that leave the shape at rest under it (eq. 3)."""
    p = controller_parameters
    decomposition = DynamicsDecomposition(make_plant(p), p.n)
    d = decomposition.evaluate(q, np.zeros(6 + p.n))
    weight_B = d.R_WB.T @ np.array([0.0, 0.0, d.m * p.gravity])
    F0 = np.array([weight_B @ p.z1, weight_B @ np.asarray(p.z1_perp)])
    F0_B = F0[0] * p.z1 + F0[1] * np.asarray(p.z1_perp)
    torques = d.shape_torques(np.zeros(3 + p.n), F0_B)
    return np.concatenate([F0, torques])


@dataclass
class RotorActuation:
    """The rotor platform's systems between the delayed command and the plant."""
    allocation: RotorAllocation
    motors: object       # the motors' LinearSystem, or None (instantaneous)
    joint_lag: object    # the joint torques' lag (LinearSystem), or None
    applied: object      # the output port of the applied u: B (motor thrusts), tau_r

    def set_trim(self, root_context, trim: np.ndarray) -> None:
        """The motors at the hover thrusts of ``trim``, the joint lag at its tau_r."""
        self.allocation.set_start(
            self.allocation.GetMyMutableContextFromRoot(root_context), trim[:WRENCH_SIZE])
        if self.motors is not None:
            thrusts = self.allocation.allocator.allocate(trim[:WRENCH_SIZE]).thrusts
            self.motors.GetMyMutableContextFromRoot(root_context).SetContinuousState(thrusts)
        if self.joint_lag is not None:
            self.joint_lag.GetMyMutableContextFromRoot(root_context).SetContinuousState(
                trim[WRENCH_SIZE:])


@dataclass
class Actuation:
    """Everything between the commanded u and the plant's input ports."""
    compensator: object      # the lag compensator's LinearSystem, or None
    actuators: Actuators
    disturbance: object
    mapping: object          # InputMapping, or RotorInputMapping with a platform
    rotors: RotorActuation | None = None

    @property
    def applied(self):
        """The output port of the u the plant receives (with a platform: the wrench of
        the motors' thrusts and the lagged joint torques)."""
        if self.rotors is not None:
            return self.rotors.applied
        return self.actuators.GetOutputPort("applied")

    def set_trim(self, root_context, trim: np.ndarray) -> None:
        """Starts the compensator and the actuators at ``trim`` (nothing drops at t = 0)."""
        if self.compensator is not None:
            set_trim(self.compensator, root_context, trim)
        self.actuators.SetTrim(root_context, trim)
        if self.rotors is not None:
            self.rotors.set_trim(root_context, np.asarray(trim, dtype=float))


def add_actuation(builder: DiagramBuilder, resolved: ResolvedScenario, plant, command,
                  trim: np.ndarray | None = None) -> Actuation:
    """command -> [lag_compensator] -> actuators -> input_mapping (+ disturbance) -> plant.

    With a ``platform``, the lag compensator acts on tau_r only, the actuators keep
    their delay and lose their lag, and command_split sends (F0, tau0) to
    rotor_allocation -> motors -> the rotors' Propeller, and tau_r to joint_lag (the
    actuators' lag) -> the plant.

    The compensator and actuator states default to ``trim`` when given. Shared by the
    closed loop and the benchmark's floor, which must be the same diagram."""
    scenario, parameters = resolved.scenario, resolved.parameters
    n = parameters.n
    config = scenario.controller
    platform = resolved.platform
    actuators, compensated = scenario.actuators, None
    if platform is not None:
        # The motors are the base's actuators: no lag, and no lead, on F0 and tau0.
        actuators = dataclasses.replace(actuators, lag_enabled=False)
        compensated = np.arange(command_layout(n).size) >= WRENCH_SIZE
    chain = add_actuator_chain(
        builder, actuators=actuators, size=command_layout(n).size,
        control_period=config.control_period, lead=config.lag_compensation_lead,
        pole=config.lag_compensation_pole, trim=trim, compensated=compensated)
    if scenario.disturbance.enabled:
        disturbance = builder.AddSystem(DisturbanceSource(
            config=scenario.disturbance, n=n, seed=scenario.random_seed,
            duration=scenario.duration))
    else:
        disturbance = builder.AddNamedSystem("disturbance", ConstantVectorSource(
            np.zeros(disturbance_layout(n).size)))
    base_body = resolved.names.base_body
    rotors = None
    if platform is None:
        mapping = builder.AddNamedSystem("input_mapping", InputMapping(
            plant=plant, parameters=parameters, base_body=base_body, p_BC=resolved.p_BC))
        builder.Connect(chain.applied, mapping.GetInputPort("u"))
    else:
        mapping = builder.AddNamedSystem("input_mapping", RotorInputMapping(
            plant=plant, parameters=parameters, platform=platform, base_body=base_body,
            p_BC=resolved.p_BC))
        rotors = _add_rotors(builder, resolved, chain, command,
                             config.control_period, mapping, trim)
    builder.Connect(command, chain.command)
    builder.Connect(disturbance.get_output_port(), mapping.GetInputPort("disturbance"))
    builder.Connect(plant.get_body_poses_output_port(), mapping.GetInputPort("body_poses"))
    builder.Connect(mapping.GetOutputPort("applied_spatial_force"),
                    plant.get_applied_spatial_force_input_port())
    builder.Connect(mapping.GetOutputPort("actuation"), plant.get_actuation_input_port())
    return Actuation(compensator=chain.compensator, actuators=chain.actuators,
                     disturbance=disturbance, mapping=mapping, rotors=rotors)


def _add_rotors(builder: DiagramBuilder, resolved: ResolvedScenario, chain, command,
                control_period: float, mapping, trim) -> RotorActuation:
    """command_split, rotor_allocation, motors, joint_lag and applied_input, connected
    from the actuator ``chain`` to ``mapping`` (RotorInputMapping). With the actuators'
    delay, rotor_allocation samples (F0, tau0) before the delay and holds the delayed
    thrusts itself (RotorAllocation: the same values, once per tick); the joint torques
    take the delayed command."""
    scenario, parameters = resolved.scenario, resolved.parameters
    n, platform = parameters.n, resolved.platform
    trim = None if trim is None else np.asarray(trim, dtype=float)
    split = builder.AddNamedSystem("command_split", Demultiplexer([WRENCH_SIZE, n]))
    allocator = make_allocator(platform, parameters)
    delay = chain.actuators.delay
    steps = chain.actuators.delay_steps if delay is not None and control_period > 0 else 0
    allocation = builder.AddNamedSystem("rotor_allocation", RotorAllocation(
        allocator, period=control_period, delay_steps=steps,
        start=None if trim is None else trim[:WRENCH_SIZE]))
    builder.Connect(chain.applied, split.get_input_port())
    if steps:
        sampled = builder.AddNamedSystem("command_sample", Demultiplexer([WRENCH_SIZE, n]))
        builder.Connect(delay_input(chain, command), sampled.get_input_port())
        builder.Connect(sampled.get_output_port(0), allocation.get_input_port())
    else:
        builder.Connect(split.get_output_port(0), allocation.get_input_port())
    thrusts, motor_system = allocation.GetOutputPort("thrusts"), None
    if not platform.instantaneous_motors:
        hover = None if trim is None else allocator.allocate(trim[:WRENCH_SIZE]).thrusts
        motor_system = builder.AddNamedSystem(
            "motors", motors(platform.time_constants(), start=hover))
        builder.Connect(thrusts, motor_system.get_input_port())
        thrusts = motor_system.get_output_port()
    builder.Connect(thrusts, mapping.GetInputPort("thrusts"))
    joints, joint_lag = split.get_output_port(1), None
    if scenario.actuators.lag_enabled:
        joint_lag = builder.AddNamedSystem("joint_lag", first_order_lag(
            time_constant=scenario.actuators.lag_time_constant, size=n))
        if trim is not None:
            joint_lag.configure_default_state(trim[WRENCH_SIZE:])
        builder.Connect(joints, joint_lag.get_input_port())
        joints = joint_lag.get_output_port()
    builder.Connect(joints, mapping.GetInputPort("tau_r"))
    # The applied u, for the logs: the motors' wrench and the lagged joint torques.
    wrench = builder.AddNamedSystem("rotor_wrench", MatrixGain(allocator.B))
    applied = builder.AddNamedSystem("applied_input", Multiplexer([WRENCH_SIZE, n]))
    builder.Connect(thrusts, wrench.get_input_port())
    builder.Connect(wrench.get_output_port(), applied.get_input_port(0))
    builder.Connect(joints, applied.get_input_port(1))
    return RotorActuation(allocation=allocation, motors=motor_system, joint_lag=joint_lag,
                          applied=applied.get_output_port())


def delay_input(chain, command):
    """The output port that feeds the actuators' delay: the lag compensator's, or the
    ``command`` when there is none."""
    if chain.compensator is not None:
        return chain.compensator.get_output_port()
    return command


def add_observer(builder: DiagramBuilder, resolved: ResolvedScenario, controller, state,
                 trim: np.ndarray) -> WrenchObserver:
    """command -> actuator_model -> wrench_observer (with the plant state) -> the laws
    (when ``scenario.compensation.enabled``; otherwise the estimate is only read, by the
    force loop of a force task with ``force_source: observer``).

    The observer's applied input is the command through the controller's model of the
    compensator, delay and lag (nominal values), not the actuators' own output: the
    applied input is not measured. With a platform the model has the allocation and
    the motors (ActuatorModel)."""
    scenario, controller_parameters = resolved.scenario, resolved.controller_parameters
    config = scenario.controller
    size = command_layout(controller_parameters.n).size
    model = builder.AddSystem(ActuatorModel(
        actuators=scenario.actuators, size=size, control_period=config.control_period,
        lead=config.lag_compensation_lead, pole=config.lag_compensation_pole, trim=trim,
        platform=resolved.platform, parameters=controller_parameters))
    observer = builder.AddNamedSystem("wrench_observer", WrenchObserver(
        controller_parameters=controller_parameters, config=scenario.compensation,
        control_period=config.control_period))
    builder.Connect(controller.GetOutputPort("u"), model.GetInputPort("command"))
    builder.Connect(model.GetOutputPort("applied"), observer.GetInputPort("applied"))
    builder.Connect(state, observer.GetInputPort("plant_state"))
    if scenario.compensation.enabled:
        builder.Connect(observer.GetOutputPort("wrench_estimate"),
                        controller.GetInputPort("wrench_estimate"))
    return observer


def connect_observer_force(builder: DiagramBuilder, observer: WrenchObserver,
                           loop: ForceLoop, n: int) -> None:
    """wrench_estimate's f_hat (world frame) -> the force loop's contact_force_W, through
    ``observer_force`` (a Demultiplexer into the estimate's blocks)."""
    layout = estimate_layout(n)
    split = builder.AddNamedSystem("observer_force", Demultiplexer(layout.sizes))
    builder.Connect(observer.GetOutputPort("wrench_estimate"), split.get_input_port())
    builder.Connect(split.get_output_port(layout.names.index("f_hat_W")),
                    loop.GetInputPort("contact_force_W"))


def add_contact_outputs(builder: DiagramBuilder, scenario: Scenario, plant) -> dict:
    """The tool's contact outputs, when the environment has a tool: the wrist sensor
    (``wrist_sensor``: the force the environment exerts on the tool, in the world, as the
    sensor at the weld reads it, filtered and noisy if configured), the same force from
    MultibodyPlant's contact results (``contact_force``) and the tool tip's position
    (``tool_tip``). Returns {"contact_force_W", "contact_force_true_W", "tool_tip_W":
    output port}; {} without a tool."""
    environment = scenario.environment
    if environment.tool is None:
        return {}
    sensor = builder.AddNamedSystem("wrist_sensor", WristSensor(
        plant=plant, config=environment.sensor, seed=scenario.random_seed,
        duration=scenario.duration))
    builder.Connect(plant.get_reaction_forces_output_port(),
                    sensor.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
    if environment.sensor.compensate_inertia:
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        sensor.GetInputPort("body_spatial_velocities"))
        builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                        sensor.GetInputPort("body_spatial_accelerations"))
    true_force = builder.AddNamedSystem("contact_force", ToolContactForce(plant))
    builder.Connect(plant.get_contact_results_output_port(),
                    true_force.GetInputPort("contact_results"))
    tip = builder.AddNamedSystem("tool_tip", ToolTip(plant, environment.tool))
    builder.Connect(plant.get_body_poses_output_port(), tip.GetInputPort("body_poses"))
    return {"contact_force_W": sensor.GetOutputPort("contact_force_W"),
            "contact_force_true_W": true_force.GetOutputPort("force_W"),
            "tool_tip_W": tip.GetOutputPort("p_WTip")}


def add_force_loop(builder: DiagramBuilder, scenario: Scenario, n: int, y1,
                   contact_force=None) -> ForceLoop:
    """flat_output_trajectory's y1 -> force_loop (the scenario's force_task) -> what the
    flatness inverse reads; ``contact_force`` the sensed force's output port (None: no
    tool, a zero force). With ``force_source: observer`` the force input is left for
    `connect_observer_force`."""
    loop = builder.AddNamedSystem("force_loop", ForceLoop(
        config=scenario.force_task, n=n, control_period=scenario.controller.control_period))
    builder.Connect(y1, loop.GetInputPort("y1_derivatives"))
    if scenario.force_task.force_source == "observer":
        return loop
    if contact_force is None:
        contact_force = builder.AddNamedSystem(
            "no_contact_force", ConstantVectorSource(np.zeros(3))).get_output_port()
    builder.Connect(contact_force, loop.GetInputPort("contact_force_W"))
    return loop


def logged_ports(*, state, command, actuation, source, diagnostics=None) -> dict:
    """{name: output port} of what the figures and metrics read: the plant state, the
    command and the applied input, the shape law's diagnostics (when the controller has
    them), the disturbance and the desired end-effector pose."""
    ports = {"plant_state": state, "command": command, "applied": actuation.applied}
    if actuation.rotors is not None:
        allocation = actuation.rotors.allocation
        ports.update(rotor_thrust_commands=allocation.GetOutputPort("thrusts"),
                     allocation_status=allocation.GetOutputPort("status"))
        if actuation.rotors.motors is not None:
            ports["rotor_thrusts"] = actuation.rotors.motors.get_output_port()
    if diagnostics is not None:
        ports["shape_diagnostics"] = diagnostics
    ports.update(disturbance=actuation.disturbance.get_output_port(),
                 R_WE_desired=source.GetOutputPort("R_WE_derivatives"),
                 p_WE_desired=source.GetOutputPort("p_WE_derivatives"))
    return ports


def controller_state(builder: DiagramBuilder, resolved: ResolvedScenario, state):
    """The state the controllers read: the plant's, or, when the controller's base frame
    C is not the plant's base frame (``resolved.p_BC``), the state of C
    (``controller_base_frame``: systems.base_frame)."""
    if resolved.p_BC is None:
        return state
    shift = builder.AddNamedSystem("controller_base_frame", ControllerBaseFrame(
        n=resolved.n, p_BC=resolved.p_BC))
    builder.Connect(state, shift.GetInputPort("plant_state"))
    return shift.GetOutputPort("state")


def add_loggers(builder: DiagramBuilder, ports: dict, period: float) -> dict:
    """{name: VectorLogSink named ``log_<name>``} of every {name: output port}."""
    loggers = {}
    for name, port in ports.items():
        logger = LogVectorOutput(port, builder, period)
        logger.set_name(f"log_{name}")
        loggers[name] = logger
    return loggers


@dataclass
class ClosedLoopBase:
    """What ``simulate``, ``make_simulator``, ``time_series`` and ``metrics`` read of a
    built closed loop: the paper's ClosedLoop (build_diagram) and the quadrotor
    baseline's QuadrotorClosedLoop (quadrotor.diagram.build_quadrotor_diagram).
    ``resolved`` is what the diagram was built from (its scenario a copy taken then)."""
    diagram: Diagram
    resolved: ResolvedScenario
    plant: object
    controller: object    # the controller system (CascadeController, GeometricController)
    actuation: "Actuation"
    loggers: dict         # name -> VectorLogSink (logged_ports)
    initial_state: tuple  # the plant's (q, v) at t = 0
    trim: np.ndarray      # the command the actuators start at

    @property
    def scenario(self) -> Scenario:
        """A copy of the scenario the closed loop was built from."""
        return self.resolved.scenario

    @property
    def parameters(self) -> AerialManipulatorParameters:
        """The true plant's parameters."""
        return self.resolved.parameters

    @property
    def controller_parameters(self) -> AerialManipulatorParameters:
        """The controller's model."""
        return self.resolved.controller_parameters

    @property
    def inertia_factors(self) -> list:
        return self.resolved.inertia_factors

    #: Whether the controller stops a diverged run itself (its tick returns
    #: ReachedTermination); if not, make_simulator adds a per-step monitor.
    stops_diverged_runs: typing.ClassVar[bool] = False
    #: Whether the controller is the paper's shape law (27): its diagnostics are logged
    #: and Theorem 2's condition (28) applies.
    has_shape_law: typing.ClassVar[bool] = False

    def set_initial_velocities(self, root_context) -> None:
        """Sets the plant's velocities of ``root_context`` to the scenario's initial ones
        (MultibodyPlant keeps no default velocities)."""
        self.plant.SetVelocities(self.plant.GetMyMutableContextFromRoot(root_context),
                                 self.initial_state[1])

    def jumps(self, root_context) -> tuple:
        """((time, |xi_e| before), ...) of the hybrid law's jumps in ``root_context``
        (a closed loop without one has none)."""
        return ()

    def check_built_from(self, scenario: Scenario) -> None:
        """BadInputError unless ``scenario`` is (still) the one this was built from."""
        changed = scenario_difference(self.resolved.source or self.scenario, scenario)
        if changed is not None:
            raise BadInputError(
                f"the scenario differs from the one the closed loop was built from (in "
                f"{changed}): the diagram keeps the values it was built with; call "
                "build_diagram(scenario) again after changing a scenario")


@dataclass
class ClosedLoop(ClosedLoopBase):
    """The paper's closed loop: the built diagram and handles on its parts (``controller``
    is the CascadeController)."""
    source: FlatOutputTrajectorySource
    inverse: FlatnessInverse
    scene_graph: object = None
    visualization: object = None  # drake_aerial.visualization.scene.Visualization or None
    force_loop: object = None     # the ForceLoop of a force task, or None
    #: {name: output port} of the contact with the environment (add_contact_outputs):
    #: empty without a tool.
    ports: dict = dataclasses.field(default_factory=dict)

    stops_diverged_runs: typing.ClassVar[bool] = True  # the shape controller does
    has_shape_law: typing.ClassVar[bool] = True

    def jumps(self, root_context) -> tuple:
        shape = self.controller.shape
        return shape.jumps(shape.GetMyContextFromRoot(root_context))

def scenario_difference(a: Scenario, b: Scenario) -> str | None:
    """The first field (dotted path) in which two scenarios differ, or None."""
    if a is b:
        return None
    if not isinstance(b, Scenario):
        return "its type"
    try:
        b_data = yaml_load(data=yaml_dump_typed(b))
    except Exception:  # noqa: BLE001 - a value the YAML schema cannot hold
        return "a field whose value is not of the schema's type"
    return _first_difference(yaml_load(data=yaml_dump_typed(a)), b_data, "")


def _first_difference(a, b, path: str) -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in list(a) + [k for k in b if k not in a]:
            found = _first_difference(a.get(key), b.get(key), f"{path}.{key}" if path
                                      else str(key))
            if found is not None:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            found = _first_difference(x, y, f"{path}[{i}]")
            if found is not None:
                return found
        return None
    return None if repr(a) == repr(b) else (path or "the scenario")


def build_diagram(scenario: Scenario, *, meshcat=None, trajectory=None,
                  joint_references=None) -> ClosedLoop:
    """One runner, hardware_sim style: every block named, a continuous plant with its
    SceneGraph, and a default context at the scenario's start. With a ``meshcat``
    (pydrake.geometry.Meshcat), the run is drawn there (``ClosedLoop.visualization``).
    ``trajectory`` (e.g. a Drake PiecewisePose) and ``joint_references`` (JointReference
    or Drake Trajectory entries) replace the scenario's own (Scenario.flat_output)."""
    if not isinstance(scenario, Scenario):
        raise TypeError(f"build_diagram needs a Scenario (see load_scenario), got "
                        f"{type(scenario).__name__}")
    # What the scenario derives, once (the model, the parameters, the flat output).
    resolved = resolve(scenario, trajectory=trajectory, joint_references=joint_references)
    scenario, parameters = resolved.scenario, resolved.parameters
    pose_trajectory, references = resolved.pose_trajectory, resolved.joint_references
    controller_parameters = resolved.controller_parameters
    builder = DiagramBuilder()
    plant, scene_graph = add_plant_with_scene_graph(
        builder, parameters, url=resolved.model.url, model_file=resolved.model.loaded,
        environment=scenario.environment, platform=resolved.platform)
    contact_ports = add_contact_outputs(builder, scenario, plant)
    q0, v0 = initial_plant_state(resolved)
    plant.SetDefaultPositions(q0)
    trim = hover_trim(controller_parameters, q0)
    source = builder.AddNamedSystem("flat_output_trajectory", FlatOutputTrajectorySource(
        pose_trajectory=pose_trajectory, joint_references=references))
    # r1a,d and phi start on the branches nearest the actual configuration, every joint
    # with limits on the branch inside them (planning.branches).
    branches = reference_branches(
        parameters, resolved.initial_rotation, scenario.initial_joints,
        resolved.joint_limits,
        lambda: evaluate_flat_output(pose_trajectory, references, 0.0))
    phi0 = branches.phi
    inverse = builder.AddNamedSystem("flatness_inverse", FlatnessInverse(
        parameters=controller_parameters, initial_r1a=branches.r1a, initial_phi=phi0,
        rest_offsets=branches.rest_offsets))
    compensated = scenario.compensation.enabled
    controller = builder.AddSystem(CascadeController(
        controller_parameters=controller_parameters, config=scenario.controller,
        initial_phi=phi0, compensated=compensated,
        anti_windup=resolved.platform is not None))
    y1, force_loop = source.GetOutputPort("y1_derivatives"), None
    if scenario.force_task is not None:
        force_loop = add_force_loop(builder, scenario, parameters.n, y1,
                                    contact_ports.get("contact_force_W"))
        y1 = force_loop.GetOutputPort("y1_derivatives")
    builder.Connect(y1, inverse.GetInputPort("y1_derivatives"))
    state = plant.get_state_output_port()
    control_state = controller_state(builder, resolved, state)
    builder.Connect(control_state, controller.GetInputPort("plant_state"))
    builder.Connect(inverse.GetOutputPort("y2_derivatives"),
                    controller.GetInputPort("y2_derivatives"))
    actuation = add_actuation(builder, resolved, plant, controller.GetOutputPort("u"),
                              trim=trim)
    if actuation.rotors is not None:  # conditional integration (docs/design.md)
        builder.Connect(actuation.rotors.allocation.GetOutputPort("status"),
                        controller.GetInputPort("allocation_status"))
    if scenario.joint_stops.enabled:
        stops = builder.AddNamedSystem("joint_stops", JointStops(
            n=parameters.n, config=scenario.joint_stops,
            limits=[(limit.lower, limit.upper) for limit in resolved.joint_limits]))
        builder.Connect(state, stops.GetInputPort("plant_state"))
        builder.Connect(stops.GetOutputPort("generalized_force"),
                        plant.get_applied_generalized_force_input_port())
    observer = None
    observer_source = (force_loop is not None
                       and scenario.force_task.force_source == "observer")
    if compensated or observer_source:
        observer = add_observer(builder, resolved, controller, control_state, trim)
    if observer_source:
        connect_observer_force(builder, observer, force_loop, parameters.n)
    visualization = None
    if meshcat is not None:
        from drake_aerial.visualization.scene import add_visualization
        visualization = add_visualization(builder, meshcat=meshcat, plant=plant,
                                          scene_graph=scene_graph, source=source,
                                          pose_trajectory=pose_trajectory,
                                          duration=scenario.duration,
                                          end_effector_frame=(
                                              resolved.names.end_effector_frame),
                                          contact=scenario.environment.enabled)
    # Loggers of everything the figures and metrics need.
    period = scenario.log_period
    logged = logged_ports(state=state, command=controller.GetOutputPort("u"),
                          actuation=actuation, source=source,
                          diagnostics=controller.GetOutputPort("shape_diagnostics"))
    if observer is not None:
        logged["wrench_estimate"] = observer.GetOutputPort("wrench_estimate")
    if force_loop is not None:
        logged["force_loop"] = force_loop.GetOutputPort("force_diagnostics")
    logged.update(contact_ports)
    loggers = add_loggers(builder, logged, period)
    diagram = builder.Build()
    diagram.set_name(DIAGRAM_NAME)
    return ClosedLoop(
        diagram=diagram, resolved=resolved, plant=plant, source=source, inverse=inverse, controller=controller, actuation=actuation,
        loggers=loggers, initial_state=(q0, v0), trim=trim, scene_graph=scene_graph,
        visualization=visualization, ports=contact_ports, force_loop=force_loop)
