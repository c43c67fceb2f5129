"""build_diagram(scenario): the paper's Fig. 3 as one named Drake Diagram.

    flat_output_trajectory -> flatness_inverse -> controller (locked -> shape)
      -> [lag_compensator] -> actuators (delay, lag) -> input_mapping (+ disturbance)
      -> plant -> feedback

The diagram is built by the steps of one registry (drake_aerial.loop.registry): the
paper's blocks, and each optional feature (the lag compensator, the disturbance, a rotor
platform, a world to touch and the wrist sensor, a force task, joint stops, the wrench
observer, Meshcat) from its own module, which does nothing when its configuration is
absent (docs/design.md, "Adding a feature").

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

from drake_aerial.loop.actuators import Actuation  # noqa: F401 - public here too
from drake_aerial.loop.builder import LoopBuilder
from drake_aerial.loop.plant import hover_trim, initial_plant_state  # noqa: F401 - public
from drake_aerial.loop.registry import CLOSED_LOOP, add_actuation, build_loop  # noqa: F401
from drake_aerial.loop.rotors import RotorActuation  # noqa: F401 - public here too
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.scenario import ResolvedScenario, Scenario, resolve
from drake_aerial.simulation.divergence import within_bounds
from drake_aerial.systems.flatness_inverse import FlatnessInverse
from drake_aerial.systems.locked_controller import LockedController
from drake_aerial.systems.shape_controller import ShapeController
from drake_aerial.systems.trajectory_source import FlatOutputTrajectorySource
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
                 anti_windup=False, force_feedforward=True):
        super().__init__()
        builder = DiagramBuilder()
        self.locked = builder.AddNamedSystem("locked_controller", LockedController(
            controller_parameters=controller_parameters, config=config,
            compensated=compensated, anti_windup=anti_windup,
            force_feedforward=force_feedforward))
        self.shape = builder.AddNamedSystem("shape_controller", ShapeController(
            controller_parameters=controller_parameters, config=config,
            initial_phi=initial_phi, compensated=compensated, within_bounds=within_bounds,
            force_feedforward=force_feedforward))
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
    actuation: Actuation
    loggers: dict         # name -> VectorLogSink (the steps' logged ports)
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
    is the CascadeController, or with ``controller.implementation: fused`` the
    FusedController, which runs the flatness inverse too: ``inverse`` is then None)."""
    source: FlatOutputTrajectorySource
    inverse: typing.Optional[FlatnessInverse]
    scene_graph: object = None
    visualization: object = None  # drake_aerial.visualization.scene.Visualization or None
    force_loop: object = None     # the ForceLoop of a force task, or None
    #: {name: output port} of the contact with the environment (loop.contact):
    #: empty without a tool.
    ports: dict = dataclasses.field(default_factory=dict)

    stops_diverged_runs: typing.ClassVar[bool] = True  # the shape controller does
    has_shape_law: typing.ClassVar[bool] = True

    @property
    def shape_system(self):
        """The system that holds the shape law's state (jumps, memory): the cascade's
        shape controller, or the fused controller."""
        return getattr(self.controller, "shape", self.controller)

    def divergence_reference_port(self):
        """The port of the reference y2,d that the shape law's divergence check reads."""
        if self.inverse is None:  # fused: its own output
            return self.controller.GetOutputPort("y2_derivatives")
        return self.controller.shape.GetInputPort("y2_derivatives")

    def jumps(self, root_context) -> tuple:
        shape = self.shape_system
        return shape.jumps(shape.GetMyContextFromRoot(root_context))

def scenario_difference(a: Scenario, b: Scenario) -> str | None:
    """The first field (dotted path) in which two scenarios differ, or None."""
    if a is b:
        return None
    if not isinstance(b, Scenario):
        return "its type"
    try:
        b_text = yaml_dump_typed(b)
        a_text = yaml_dump_typed(a)
        if a_text == b_text:  # (the same text loads as the same data: no field differs)
            return None
        b_data = yaml_load(data=b_text)
    except Exception:  # noqa: BLE001 - a value the YAML schema cannot hold
        return "a field whose value is not of the schema's type"
    return _first_difference(yaml_load(data=a_text), b_data, "")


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
    # The registry's steps, in order: the paper's blocks and the features present.
    loop = LoopBuilder(DiagramBuilder(), resolved, meshcat=meshcat,
                       make_controller=CascadeController, within_bounds=within_bounds)
    loggers = build_loop(loop, CLOSED_LOOP)
    diagram = loop.builder.Build()
    diagram.set_name(DIAGRAM_NAME)
    parts = loop.parts
    return ClosedLoop(
        diagram=diagram, resolved=resolved, plant=parts["plant"],
        controller=parts["controller"], actuation=Actuation.of(loop), loggers=loggers,
        initial_state=parts["initial_state"], trim=parts["trim"],
        source=parts["flat_output_trajectory"], inverse=parts.get("flatness_inverse"),
        scene_graph=parts["scene_graph"], visualization=parts.get("visualization"),
        force_loop=parts.get("force_loop"), ports=parts.get("contact_ports", {}))
