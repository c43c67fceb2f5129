"""A world the aerial manipulator can touch: walls (boxes) and pipes (cylinders) fixed in
the world, and a tool on the end effector, a sphere tip welded to the last link.

Everything here is off by default (``EnvironmentConfig()`` adds nothing to the plant), so
a scenario without an environment builds the same plant as before.

Contact is Drake's, on the continuous plant: the proximity geometry of the walls, pipes and
tool carries a contact material (Coulomb friction, point stiffness and Hunt-Crossley
dissipation, and a hydroelastic modulus used only with ``contact_model: hydroelastic``).
With point contact Drake combines two materials in series: the pair's stiffness is
k = k1 k2 / (k1 + k2) and its dissipation d = (k2 d1 + k1 d2) / (k1 + k2); the friction
coefficients combine as 2 mu1 mu2 / (mu1 + mu2). docs/design.md ("Contact with the
world") gives the measured choice of contact model, stiffness and integrator.

Angles are in radians (roll-pitch-yaw, as ``initial_base_rpy``), lengths in metres.

(No `from __future__ import annotations`: Drake's yaml_load_typed reads field types at
run time.)
"""


import math
import typing
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties, AddContactMaterial, AddRigidHydroelasticProperties,
    Box, Cylinder, ProximityProperties, Rgba, Sphere)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import ContactModel, CoulombFriction
from pydrake.multibody.tree import SpatialInertia, UnitInertia, WeldJoint

from drake_aerial.validation import BadInputError, Choice, check_count, check_positive

#: The tool's body and weld joint in the plant.
TOOL_BODY = "tool"
TOOL_JOINT = "tool_weld"


class ContactModelName(Choice):
    """The contact models a scenario may name (EnvironmentConfig.contact_model)."""
    #: Penalty point contact with Hunt-Crossley dissipation.
    POINT = "point"
    #: Hydroelastic contact (the geometry's hydroelastic_modulus).
    HYDROELASTIC = "hydroelastic"


#: Drake's contact model of each name.
CONTACT_MODELS = {ContactModelName.POINT: ContactModel.kPoint,
                  ContactModelName.HYDROELASTIC: ContactModel.kHydroelastic}
WALL_RGBA = Rgba(0.6, 0.6, 0.55, 0.6)
PIPE_RGBA = Rgba(0.55, 0.6, 0.7, 0.8)
TOOL_RGBA = Rgba(0.95, 0.75, 0.1, 1.0)


@dataclass
class ContactProperties:
    """The contact material of one geometry (combined with the other's at a contact)."""
    # Coulomb friction coefficients, static >= dynamic >= 0.
    static_friction: float = 0.5
    dynamic_friction: float = 0.5
    # Point contact: penalty stiffness (N/m) and Hunt-Crossley dissipation (s/m).
    stiffness: float = 2.0e4
    dissipation: float = 5.0
    # Hydroelastic contact (contact_model: hydroelastic): the modulus (Pa) of a compliant
    # geometry; 0 makes the geometry rigid (then the other one must be compliant).
    hydroelastic_modulus: float = 1.0e6

    def validate(self, name: str) -> None:
        for key in ("static_friction", "dynamic_friction", "dissipation",
                    "hydroelastic_modulus"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise BadInputError(f"{name}.{key}={value!r} must be a finite number >= 0")
        if self.dynamic_friction > self.static_friction:
            raise BadInputError(f"{name}.dynamic_friction={self.dynamic_friction!r} must not "
                                f"exceed {name}.static_friction={self.static_friction!r}")
        check_positive(f"{name}.stiffness", self.stiffness)

    def proximity(self, *, hydroelastic: bool, resolution_hint: float) -> ProximityProperties:
        properties = ProximityProperties()
        AddContactMaterial(self.dissipation, self.stiffness,
                           CoulombFriction(self.static_friction, self.dynamic_friction),
                           properties)
        if hydroelastic:
            if self.hydroelastic_modulus > 0:
                AddCompliantHydroelasticProperties(resolution_hint, self.hydroelastic_modulus,
                                                   properties)
            else:
                AddRigidHydroelasticProperties(resolution_hint, properties)
        return properties


@dataclass
class WallConfig(ContactProperties):
    """A box fixed in the world."""
    # The box's centre in the world (m) and its attitude, roll-pitch-yaw (rad).
    position: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Its sides along its own x, y, z (m); its own x is the wall's normal (the side
    # size[0] its thickness), along which sweeps move it.
    size: list[float] = field(default_factory=lambda: [0.1, 1.0, 1.0])


@dataclass
class PipeConfig(ContactProperties):
    """A cylinder fixed in the world, its axis along its own z."""
    position: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    radius: float = 0.05
    length: float = 1.0


@dataclass
class ToolConfig(ContactProperties):
    """A sphere tip on the end effector, welded to the last link."""
    radius: float = 0.01
    # The sphere's centre in the end-effector frame (m).
    offset: list[float] = field(default_factory=lambda: [0.05, 0.0, 0.0])
    # The tool's mass (kg), a solid sphere at the centre; 0: a massless tool, which
    # leaves the controller's model exact.
    mass: float = 0.0


@dataclass
class WristSensorConfig:
    """The force sensor at the tool's weld; ideal by default."""
    # Time constant (s) of a first-order low-pass filter on the reading; 0: none.
    filter_time_constant: float = 0.0
    # Standard deviation (N) of white Gaussian noise added to each axis, drawn from the
    # scenario's seed and held for ``noise_sample_period`` (s); 0: none.
    noise_standard_deviation: float = 0.0
    noise_sample_period: float = 1.0 / 1024.0
    # Add back the tool's inertia m a (a: its centre of mass's acceleration, as an ideal
    # accelerometer on the tool would give it), so that a tool with mass reads the
    # contact force in motion too; off: the reading is short by m a.
    compensate_inertia: bool = False

    def validate(self) -> None:
        for key in ("filter_time_constant", "noise_standard_deviation"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise BadInputError(f"environment.sensor.{key}={value!r} must be a finite "
                                    "number >= 0")
        check_positive("environment.sensor.noise_sample_period", self.noise_sample_period)


@dataclass
class EnvironmentConfig:
    walls: list[WallConfig] = field(default_factory=list)
    pipes: list[PipeConfig] = field(default_factory=list)
    # The tool; None: no tool (and no contact force ports).
    tool: typing.Optional[ToolConfig] = None
    # "point" (penalty, Hunt-Crossley) or "hydroelastic" (a ContactModelName, written as
    # its value).
    contact_model: str = ContactModelName.POINT
    # The continuous plant's regularised (Stribeck) friction: the slip speed (m/s) at
    # which friction reaches its Coulomb value. Smaller is stiffer (see docs/design.md).
    stiction_tolerance: float = 0.01
    sensor: WristSensorConfig = field(default_factory=WristSensorConfig)

    @property
    def enabled(self) -> bool:
        return bool(self.walls or self.pipes or self.tool is not None)

    def validate(self) -> "EnvironmentConfig":
        self.contact_model = ContactModelName.read("environment.contact_model",
                                                   self.contact_model)
        check_positive("environment.stiction_tolerance", self.stiction_tolerance)
        for kind in ("walls", "pipes"):  # (bounds.LIST_BOUNDS)
            check_count(EnvironmentConfig, kind, getattr(self, kind), f"environment.{kind}")
        for kind, items in (("walls", self.walls), ("pipes", self.pipes)):
            for i, item in enumerate(items):
                name = f"environment.{kind}[{i}]"
                item.validate(name)
                _check_vector(f"{name}.position", item.position)
                _check_vector(f"{name}.rpy", item.rpy)
                if kind == "walls":
                    _check_vector(f"{name}.size", item.size, positive=True)
                else:
                    check_positive(f"{name}.radius", item.radius)
                    check_positive(f"{name}.length", item.length)
        if self.tool is not None:
            self.tool.validate("environment.tool")
            check_positive("environment.tool.radius", self.tool.radius)
            _check_vector("environment.tool.offset", self.tool.offset)
            if not (math.isfinite(self.tool.mass) and self.tool.mass >= 0):
                raise BadInputError(f"environment.tool.mass={self.tool.mass!r} must be a "
                                    "finite number >= 0")
        if (self.contact_model == ContactModelName.HYDROELASTIC and self.tool is not None
                and self.tool.hydroelastic_modulus == 0):
            for name, item in self._obstacles():
                if item.hydroelastic_modulus == 0:
                    raise BadInputError(
                        f"{name}.hydroelastic_modulus and environment.tool."
                        "hydroelastic_modulus are both 0: two rigid hydroelastic "
                        "geometries cannot touch")
        self.sensor.validate()
        return self

    def _obstacles(self):
        yield from ((f"environment.walls[{i}]", w) for i, w in enumerate(self.walls))
        yield from ((f"environment.pipes[{i}]", p) for i, p in enumerate(self.pipes))


def _check_vector(name: str, value, *, positive: bool = False) -> None:
    if len(value) != 3:
        raise BadInputError(f"{name}={value!r} must be a 3-vector")
    if positive and not all(v > 0 for v in value):
        raise BadInputError(f"{name}={value!r} must be 3 positive lengths")


@dataclass(frozen=True)
class Environment:
    """What ``add_environment`` put in the plant."""
    config: EnvironmentConfig
    tool_body: object = None        # the tool's RigidBody, or None
    tool_joint: object = None       # its WeldJoint (parent: the last link, child: tool)


def add_environment(plant, config: EnvironmentConfig, end_effector_frame: str
                    ) -> Environment:
    """Adds the walls, pipes and tool of ``config`` to the (not yet finalized) plant, with
    proximity and illustration geometry, and sets the plant's contact model and stiction
    tolerance. Adds nothing at all when ``config`` is empty."""
    if not config.enabled:
        return Environment(config=config)
    config.validate()
    plant.set_contact_model(CONTACT_MODELS[config.contact_model])
    plant.set_stiction_tolerance(config.stiction_tolerance)
    hydroelastic = config.contact_model == ContactModelName.HYDROELASTIC
    world = plant.world_body()
    for i, wall in enumerate(config.walls):
        X_WG = RigidTransform(RollPitchYaw(wall.rpy), wall.position)
        shape = Box(*wall.size)
        _register(plant, world, X_WG, shape, f"wall_{i}", wall, WALL_RGBA,
                  hydroelastic, resolution_hint=min(wall.size))
    for i, pipe in enumerate(config.pipes):
        X_WG = RigidTransform(RollPitchYaw(pipe.rpy), pipe.position)
        _register(plant, world, X_WG, Cylinder(pipe.radius, pipe.length), f"pipe_{i}",
                  pipe, PIPE_RGBA, hydroelastic, resolution_hint=pipe.radius / 2)
    tool = config.tool
    if tool is None:
        return Environment(config=config)
    ee = plant.GetFrameByName(end_effector_frame)
    offset = np.asarray(tool.offset, float)
    if tool.mass > 0:
        inertia = SpatialInertia.MakeFromCentralInertia(
            tool.mass, offset, tool.mass * UnitInertia.SolidSphere(tool.radius))
    else:
        inertia = SpatialInertia.Zero()
    body = plant.AddRigidBody(TOOL_BODY, ee.body().model_instance(), inertia)
    # The tool's frame is the end-effector frame: offsets are in it.
    joint = plant.AddJoint(WeldJoint(TOOL_JOINT, ee, body.body_frame(), RigidTransform()))
    _register(plant, body, RigidTransform(offset), Sphere(tool.radius), "tool_tip", tool,
              TOOL_RGBA, hydroelastic, resolution_hint=tool.radius / 2)
    length = float(np.linalg.norm(offset))
    if length > tool.radius:  # a stick from the end effector to the sphere (visual only)
        z = offset / length
        stick = RigidTransform(RotationMatrix.MakeFromOneVector(z, 2), 0.5 * offset)
        plant.RegisterVisualGeometry(body, stick, Cylinder(0.25 * tool.radius, length),
                                     "tool_stick", _color(TOOL_RGBA))
    return Environment(config=config, tool_body=body, tool_joint=joint)


def _register(plant, body, X_BG, shape, name, material: ContactProperties, rgba,
              hydroelastic: bool, resolution_hint: float) -> None:
    plant.RegisterCollisionGeometry(body, X_BG, shape, f"{name}_collision",
                                    material.proximity(hydroelastic=hydroelastic,
                                                       resolution_hint=resolution_hint))
    plant.RegisterVisualGeometry(body, X_BG, shape, f"{name}_visual", _color(rgba))


def _color(rgba: Rgba) -> np.ndarray:
    return np.array([rgba.r(), rgba.g(), rgba.b(), rgba.a()])


def tool_axis(tool: ToolConfig) -> np.ndarray:
    """The tool's axis in the end-effector frame: along the offset (the EE x axis for a
    sphere centred on the end effector)."""
    offset = np.asarray(tool.offset, float)
    norm = float(np.linalg.norm(offset))
    return offset / norm if norm > 0 else np.array([1.0, 0.0, 0.0])


def tool_tip_in_tool_frame(tool: ToolConfig) -> np.ndarray:
    """The tool tip in the tool (= end-effector) frame: the point of the sphere furthest
    along the tool's axis, the point that touches a surface the tool is pushed into
    along its axis."""
    return np.asarray(tool.offset, float) + tool.radius * tool_axis(tool)


def tool_tip_position(plant, context, tool: ToolConfig | None = None) -> np.ndarray:
    """p_WTip (m): the tool tip (``tool_tip_in_tool_frame``) in the world at the plant
    ``context``. ``tool`` is the environment's ToolConfig; without it the sphere is read
    from the plant's tool geometry (the context must then be part of a diagram with the
    plant's SceneGraph, as the closed loop's is)."""
    body = plant.GetBodyByName(TOOL_BODY)
    X_WT = body.EvalPoseInWorld(context)
    if tool is None:
        inspector = plant.get_geometry_query_input_port().Eval(context).inspector()
        (geometry,) = plant.GetCollisionGeometriesForBody(body)
        offset = inspector.GetPoseInFrame(geometry).translation()
        tool = ToolConfig(radius=inspector.GetShape(geometry).radius(),
                          offset=list(offset))
    return X_WT @ tool_tip_in_tool_frame(tool)
