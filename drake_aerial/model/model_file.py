"""A model of your own, from a URDF, SDFormat or xacro file read by Drake's Parser.

``load_model_file(ModelFile(...))`` expands a xacro file (``model.xacro_file``), finds
the chain from the base to the end-effector frame in a first parse, prepares the text
(``model.prepare``: the movable joints off the arm welded at zero, the collision
geometry Drake cannot use left out), parses it, checks that it is the paper's class of
platform (one free body, the base; a chain of revolute joints from it to the
end-effector frame), lumps every body welded to an arm body into it
(``model.lumping``), reads the geometry into the parameters in the controller's base
frame C and the links' parameter frames (``model.chain``), and returns a
``LoadedModel``: the parameters for the controllers' models, the names of the chain,
the joint limits, and what was changed (``LoadedModel.notes``). The plant of a run is
parsed from the prepared file itself (``LoadedModel.add_to``), so its visuals and meshes
are the file's; a URDF's lumped groups are merged into one body each there
(``model.merging``). Every problem is one BadInputError line naming the element.
"""

# (No `from __future__ import annotations`: Drake's yaml_load_typed reads ModelFile's
# field types at run time.)

import copy
import logging
import math
import numbers
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import DiagramBuilder

from drake_aerial.model import file_checks, lumping, merging, packages
from drake_aerial.model.chain import (
    ANGLE_TOLERANCE, MAX_JOINT1_OFFSET, POSITION_TOLERANCE, BodyGeometry, ChainGeometry,
    JointGeometry, controller_base_origin, parameters_from_chain)
from drake_aerial.model.includes import check_includes
from drake_aerial.model.native_stderr import held_back
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.parsing import (
    add_models, errors_of, joints_off_the_arm, kind_of, prefixed, tree_of)
from drake_aerial.model.plant import ModelNames, add_package, check_layout
from drake_aerial.model.prepare import USABLE_MESHES, prepare
from drake_aerial.model.xacro_file import expand, is_xacro
from drake_aerial.bounds import MAX_JOINTS, MAX_MAGNITUDE
from drake_aerial.validation import BadInputError, check_fields, one_line, plain, shown

#: The file types read (Drake's Parser reads others too: not this release).
SUFFIXES = (".urdf", ".sdf", ".xacro")
#: The largest angle_tolerance (rad): z1_perp is corrected by up to this angle.
MAX_ANGLE_TOLERANCE = 0.01


@dataclass
class ModelFile:
    """The scenario's ``model_file``: a URDF, SDFormat or xacro file of the platform."""
    # The file: a path (in a scenario file, relative to that file's folder; from Python,
    # to the working folder), an absolute path, or a package:// URL. Meshes may be
    # package:// URLs of the file's own package (the package.xml in its folder or above)
    # or of a package of package_paths. A .xacro file (.urdf.xacro too) is expanded to
    # URDF first.
    file: str = ""
    # The floating base's body.
    base_body: str = ""
    # Any frame (a link, or a frame attached to one) on the arm's last link.
    end_effector_frame: str = ""
    # The second direction of the base force F0, in the base frame: a unit vector
    # perpendicular to joint 1's axis z1 (within angle_tolerance; then made exactly so).
    z1_perp: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Folders of the packages the file's package:// URLs and xacro's $(find NAME) name
    # (a relative one: relative to the model file's folder): each holds a package.xml,
    # or every package.xml under it is read.
    package_paths: list[str] = field(default_factory=list)
    # A xacro file's arguments (name: value, xacro's name:=value); only for .xacro.
    xacro_args: typing.Dict[str, str] = field(default_factory=dict)
    # How far (rad) z1_perp may be from perpendicular to z1 (and its norm from 1): files
    # write angles to 4 decimals (5e-5 rad each).
    angle_tolerance: float = ANGLE_TOLERANCE
    # How far (m) joint 1's axis may pass from the base COM (the controller's model moves
    # the base COM onto the axis; the weight's moment is left to feedback).
    max_joint1_offset: float = MAX_JOINT1_OFFSET


@dataclass(frozen=True)
class JointLimit:
    """A chain joint's position limits (rad), as the file gives them (+-inf: none)."""
    joint: str
    lower: float
    upper: float

    @property
    def finite(self) -> bool:
        return math.isfinite(self.lower) or math.isfinite(self.upper)


def _count(k: int, one: str, many: str) -> str:
    return f"{k} {one if k == 1 else many}"


def _list(names, at_most: int = 8) -> str:
    names = list(names)
    return ", ".join(names[:at_most]) + (", ..." if len(names) > at_most else "")


def _shown_list(names, at_most: int = 8) -> str:
    """Names read from the file, each escaped and cut (``validation.plain``)."""
    return _list((plain(name) for name in names), at_most)


@dataclass(frozen=True)
class LoadedModel:
    """A checked model file: what the run and the controllers need of it."""
    model_file: ModelFile
    #: The file's path on this machine (a package:// URL resolved).
    path: str
    names: ModelNames
    joint_limits: tuple[JointLimit, ...]
    _parameters: AerialManipulatorParameters
    #: The origin of the controller's base frame C in the file's base frame B (m): C is
    #: parallel to B, its origin the point of joint 1's axis nearest the (lumped) base
    #: COM, the COM itself when it is on the axis. The parameters are expressed in C.
    p_BC: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: The distance of the lumped base COM from joint 1's axis (m).
    joint1_offset: float = 0.0
    #: m g d (N m): the lumped base's weight times joint1_offset, the largest moment
    #: about C of the weight acting at the true base COM (its lever arm is horizontal),
    #: which the controller's model (its base COM at C) does not have.
    gravity_moment: float = 0.0
    #: The bodies with mass lumped into an arm body: (body, into body, mass in kg).
    lumped: tuple[lumping.Lump, ...] = ()
    #: The movable joints off the arm, welded at their zero position in the plant.
    welded_joints: tuple[str, ...] = ()
    #: The collision geometries left out without contact (all of the file's) and with
    #: contact (the meshes Drake's contact cannot use, of the types unusable_meshes).
    left_out_collisions: int = 0
    unusable_collisions: int = 0
    unusable_meshes: tuple[str, ...] = ()
    #: Each chain joint's damping b (N m s/rad), kept in the plant.
    damping: tuple[tuple[str, float], ...] = ()
    #: The run's texts without and with contact, prepared and, for a URDF, its lumped
    #: groups merged (None: the file as it is).
    _texts: tuple = (None, None)

    @property
    def parameters(self) -> AerialManipulatorParameters:
        """A copy of the parameters extracted from the file."""
        return copy.deepcopy(self._parameters)

    def add_to(self, plant: MultibodyPlant, *, contact: bool = False):
        """Parses the prepared file into ``plant`` (not finalized) with one actuator per
        chain joint; without ``contact`` the file's collision geometry is left out.
        Returns the model instance."""
        path = Path(self.path)
        instance, _, _ = _parse_chain(plant, self.model_file, path, self._texts[bool(contact)])
        return instance

    def notes(self, *, contact: bool) -> list[str]:
        """One line per change the loading made to the file's model (``contact``: the
        scenario keeps the file's collision geometry)."""
        notes = []
        if self.lumped:
            mass = sum(lump.mass for lump in self.lumped)
            notes.append(f"lumped {_count(len(self.lumped), 'body', 'bodies')} ({mass:.3g} "
                         "kg): " + _list(f"{plain(lump.body)} into {plain(lump.into)}"
                                         for lump in self.lumped))
        if self.welded_joints:
            notes.append(f"welded {_count(len(self.welded_joints), 'joint', 'joints')} off "
                         f"the arm at their zero position: {_shown_list(self.welded_joints)}")
        left_out = self.unusable_collisions if contact else self.left_out_collisions
        if left_out:
            why = (f"meshes {_shown_list(self.unusable_meshes)}: Drake's contact takes "
                   f"{', '.join(USABLE_MESHES)}" if contact else "no contact in this scenario")
            what = _count(left_out, "collision geometry", "collision geometries")
            notes.append(f"left out {what} ({why})")
        damped = [(joint, b) for joint, b in self.damping if b != 0.0]
        if damped:
            notes.append("joint damping kept in the plant, left to feedback: " + ", ".join(
                f"{plain(joint)} {b:g} N m s/rad" for joint, b in damped))
        if self.joint1_offset > POSITION_TOLERANCE:
            notes.append(
                f"joint 1's axis passes {100 * self.joint1_offset:.2f} cm from the base COM: "
                "the controller's base COM is moved onto it; the weight leaves a moment of "
                f"up to {self.gravity_moment:.2g} N m to feedback")
        elif any(x != 0.0 for x in self.p_BC):
            notes.append("the controller's base frame is the file's moved onto the base COM, "
                         f"by ({', '.join(f'{x:.4g}' for x in self.p_BC)}) m")
        return notes


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _check_fields(spec: ModelFile) -> None:
    if not isinstance(spec, ModelFile):
        raise BadInputError(f"model_file must be a ModelFile, got {type(spec).__name__}")
    for name in ("file", "base_body", "end_effector_frame"):
        value = getattr(spec, name)
        if not isinstance(value, str) or not value:
            raise BadInputError(f"model_file.{name} must be given (a non-empty string)")
    paths = spec.package_paths
    if not isinstance(paths, (list, tuple)) or not all(
            isinstance(p, str) and p for p in paths):
        raise BadInputError(f"model_file.package_paths={paths!r} must be a list of folders "
                            "(non-empty strings)")
    args = spec.xacro_args
    if not isinstance(args, dict) or not all(
            isinstance(k, str) and k and ":=" not in k and isinstance(v, str)
            for k, v in args.items()):
        raise BadInputError(f"model_file.xacro_args must map argument names to strings "
                            f"(name: value), got {args!r}"[:300])
    tol = spec.angle_tolerance
    if not (_is_number(tol) and 0 < tol <= MAX_ANGLE_TOLERANCE):
        raise BadInputError(f"model_file.angle_tolerance={tol!r} must be in (0, "
                            f"{MAX_ANGLE_TOLERANCE:g}] rad")
    bound = spec.max_joint1_offset
    if not (_is_number(bound) and math.isfinite(bound) and bound >= 0):
        raise BadInputError(f"model_file.max_joint1_offset={bound!r} must be a finite "
                            "distance >= 0 (m)")


def resolve_path(spec: ModelFile) -> Path:
    """The file of ``spec.file`` on this machine: a path, or a package:// URL through
    Drake's package map (this package's and Drake's own packages)."""
    _check_fields(spec)
    text = spec.file
    if "://" in text:
        parser = Parser(MultibodyPlant(0.0))
        add_package(parser)
        try:
            path = Path(parser.package_map().ResolveUrl(text))
        except Exception as e:  # noqa: BLE001 - Drake's errors are RuntimeErrors
            raise BadInputError(f"model_file.file={text!r}: {one_line(e)}") from None
    else:
        path = Path(text).expanduser()
    if not path.is_file():
        raise BadInputError(f"model_file.file={text!r}: "
                            f"{'is not a regular file' if path.exists() else 'does not exist'}")
    if path.suffix.lower() not in SUFFIXES:
        raise BadInputError(f"model_file.file={text!r}: this release reads URDF (.urdf) and "
                            "SDFormat (.sdf) files, and xacro files (.xacro, .urdf.xacro) "
                            "expanded to URDF")
    if spec.xacro_args and not is_xacro(path):
        raise BadInputError(f"model_file.xacro_args given for {path.name}, which is not a "
                            "xacro file (.xacro)")
    return path.absolute()


_CACHE: dict = {}


def load_model_file(spec: ModelFile) -> LoadedModel:
    """Parses and checks the model file (once per file version and fields)."""
    path = resolve_path(spec)
    stat = path.stat()
    expanded = None
    text = file_checks.read_text(path, f"model file {path.name}")
    package_map = packages.populate(PackageMap(), path, spec.package_paths)
    included = []
    if is_xacro(path):
        expanded = expand(path, spec.xacro_args, package_map)
        file_checks.check_text(expanded, "urdf", f"model file {path.name} (as expanded)")
    else:
        root = file_checks.check_text(text, kind_of(path), f"model file {path.name}")
        if kind_of(path) == "sdf":
            included = check_includes(root, path, package_map, f"model file {path.name}")
    versions = tuple((str(file), file.stat().st_mtime_ns, file.stat().st_size)
                     for file in included)
    key = (str(path), stat.st_mtime_ns, stat.st_size, versions, expanded, spec.base_body,
           spec.end_effector_frame, repr(list(spec.z1_perp)), tuple(spec.package_paths),
           tuple(sorted(spec.xacro_args.items())), float(spec.angle_tolerance),
           float(spec.max_joint1_offset))
    if key not in _CACHE:
        _CACHE[key] = _load(copy.deepcopy(spec), path, expanded)
    return _CACHE[key]


def _prepared(spec: ModelFile, path: Path, expanded, *, as_text: bool = False):
    """The texts to parse without and with contact, what they leave out, the joints
    welded; ``as_text``: a text even where the file needs no change."""
    weld = joints_off_the_arm(path, expanded, spec.package_paths, spec.base_body,
                              spec.end_effector_frame)
    source = expanded if expanded is not None else file_checks.read_text(path)
    texts = [prepare(source, kind_of(path), path.parent, weld, contact=contact,
                     from_string=expanded is not None or as_text)
             for contact in (False, True)]
    return texts, weld


def _run_texts(spec: ModelFile, path: Path, expanded, plant, instance, chain, found,
               texts: tuple) -> tuple:
    """The texts the run's plant is parsed from: a URDF's lumped groups merged into one
    body each (``model.merging``), else the prepared ones."""
    arm_bodies = [plant.GetBodyByName(spec.base_body, instance)] + [
        joint.child_body() for joint in chain]
    if kind_of(path) != "urdf" or not merging.merged_bodies(plant, instance, arm_bodies,
                                                            found):
        return texts
    (bare, full), _ = _prepared(spec, path, expanded, as_text=True)
    return tuple(merging.merge_urdf(prepared.text, plant, instance, arm_bodies, found)
                 for prepared in (bare, full))


def _load(spec: ModelFile, path: Path, expanded) -> LoadedModel:
    (bare, full), weld = _prepared(spec, path, expanded)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    warnings = []
    instance, chain, limits = _parse_chain(plant, spec, path, full.text, warnings=warnings)
    with errors_of(path, full.text), held_back(f"model file {path.name}"):
        plant.Finalize()
    with prefixed(path):
        names = _names(spec, chain)
        welded = tuple(name for name in weld
                       if plant.GetJointByName(name, instance).type_name() == "weld")
        check_layout(plant, len(chain), names)
        geometry, found = _geometry(plant, instance, spec, chain)
        _check_numbers(geometry)
        parameters = _held_to_bounds(parameters_from_chain(geometry), chain)
        p_BC, offset = controller_base_origin(geometry)
    for line in warnings:  # (Drake's own, made safe) once the file is taken
        logging.getLogger("drake").warning("%s", line)
    return LoadedModel(
        model_file=spec, path=str(path), names=names, joint_limits=limits,
        _parameters=parameters, p_BC=tuple(float(x) for x in p_BC), joint1_offset=offset,
        gravity_moment=float(parameters.base.mass * parameters.gravity * offset),
        lumped=tuple(lumping.lumps(plant, found)), welded_joints=welded,
        left_out_collisions=bare.left_out_collisions,
        unusable_collisions=full.left_out_collisions, unusable_meshes=full.unusable,
        damping=tuple((joint.name(), float(joint.default_damping())) for joint in chain),
        _texts=_run_texts(spec, path, expanded, plant, instance, chain, found,
                          (bare.text, full.text)))


def _parse_chain(plant: MultibodyPlant, spec: ModelFile, path: Path, text, *,
                 warnings: list | None = None):
    """Parses the file (or its prepared ``text``) into the plant and finds the chain;
    returns (model instance, the chain's revolute joints, their limits). Adds the chain
    joints' missing actuators. ``warnings``: a list for Drake's parse warnings."""
    instances = add_models(plant, path, text, spec.package_paths, warnings=warnings)
    with prefixed(path):
        file_checks.check_counts({"bodies": plant.num_bodies() - 1,
                                  "joints": plant.num_joints(),
                                  "geometries": _geometries(plant)}, "with its includes")
        if len(instances) != 1:
            raise BadInputError(f"the file holds {len(instances)} models; this release "
                                "takes one")
        (instance,) = instances
        chain = _chain(plant, instance, spec)
        limits = tuple(JointLimit(joint.name(), float(joint.position_lower_limits()[0]),
                                  float(joint.position_upper_limits()[0]))
                       for joint in chain)
        _add_actuators(plant, chain)
    return instance, chain, limits


def _article(kind: str) -> str:
    return "an" if kind[:1] in "aeiou" else "a"


def _names_of(items) -> str:
    return _shown_list(sorted(items))


def _geometries(plant: MultibodyPlant) -> int:
    """The geometries the parse registered (none without a SceneGraph)."""
    if not plant.geometry_source_is_registered():
        return 0
    bodies = [plant.get_body(BodyIndex(i)) for i in range(plant.num_bodies())]
    return sum(len(plant.GetVisualGeometriesForBody(body)) +
               len(plant.GetCollisionGeometriesForBody(body)) for body in bodies)


_WHAT = {"mass": "mass", "p_WB": "position", "com_B": "centre of mass",
         "inertia_B": "inertia", "position": "position"}


def _check_numbers(geometry: ChainGeometry) -> None:
    """Every number read from the file's plant finite and within bounds.MAX_MAGNITUDE
    (as a custom_model's), before any arithmetic on them: beyond it products overflow."""
    items = [(f"body {shown(body.name)}", body) for body in
             [geometry.base] + [joint.child for joint in geometry.joints]]
    checks = [(what, key, getattr(body, key)) for what, body in items
              for key in ("mass", "p_WB", "com_B", "inertia_B")]
    checks += [(f"joint {shown(joint.name)}", "position", joint.p_W)
               for joint in geometry.joints]
    checks.append((f"frame {shown(geometry.end_effector_name)}", "position", geometry.p_WE))
    for what, key, value in checks:
        values = np.asarray(value, float).ravel()
        bad = values[~(np.abs(values) <= MAX_MAGNITUDE)]
        if bad.size:
            raise BadInputError(
                f"{what}: its {_WHAT[key]} holds {bad[0]:g}, beyond the bound "
                f"{MAX_MAGNITUDE:g} of every number of a model (products of such values "
                "overflow)")


def _held_to_bounds(parameters: AerialManipulatorParameters, chain: list):
    """The parameters read from the file held to the bounds of a custom_model's (every
    number finite and within bounds.MAX_MAGNITUDE), each named by its body."""
    check_fields(parameters.base, "base body: ")
    for joint, link in zip(chain, parameters.links):
        check_fields(link, f"link {shown(joint.child_body().name())} (joint "
                           f"{shown(joint.name())}): ")
    return parameters


def _chain(plant: MultibodyPlant, instance, spec: ModelFile) -> list:
    """The chain's revolute joints, joint 1 first, after the paper's class checks."""
    world = plant.world_body().index()
    bodies = [plant.get_body(i) for i in plant.GetBodyIndices(instance)]
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    inboard = tree_of(plant, instance)
    if not plant.HasBodyNamed(spec.base_body, instance):
        raise BadInputError(f"model_file.base_body={shown(spec.base_body)}: no such body "
                            f"(bodies: {_names_of(b.name() for b in bodies)})")
    base = plant.GetBodyByName(spec.base_body, instance)
    for joint in joints:
        if joint.parent_body().index() == world:
            raise BadInputError(
                f"joint {shown(joint.name())} ({joint.type_name()}) holds body "
                f"{shown(joint.child_body().name())} to the world; the paper's platform has "
                f"exactly one free body, the base")
    if base.index() in inboard:
        joint = inboard[base.index()]
        raise BadInputError(
            f"body {shown(base.name())} is not free: joint {shown(joint.name())} "
            f"({joint.type_name()}) holds it to body {shown(joint.parent_body().name())}; the "
            "base must be the model's one free body")
    for body in bodies:
        if body.index() not in inboard and body.index() not in (world, base.index()):
            raise BadInputError(
                f"body {shown(body.name())} is a second free body (no joint holds it to the "
                f"base {shown(base.name())}); the paper's platform has exactly one free body")
    name = spec.end_effector_frame
    if not plant.HasFrameNamed(name, instance):
        frames = [plant.get_frame(i).name() for i in plant.GetFrameIndices(instance)]
        raise BadInputError(f"model_file.end_effector_frame={shown(name)}: no such frame "
                            f"(frames: {_names_of(f for f in frames if f)})")
    body = plant.GetFrameByName(name, instance).body()
    path = []
    while body.index() != base.index():
        joint = inboard[body.index()]
        path.append(joint)
        body = joint.parent_body()
    path.reverse()
    on_chain = {base.index()} | {joint.child_body().index() for joint in path}
    chain = []
    for joint in path:
        kind = joint.type_name()
        if kind == "revolute":
            chain.append(joint)
        elif kind != "weld":
            raise BadInputError(
                f"joint {shown(joint.name())} on the chain from {shown(base.name())} to frame "
                f"{shown(name)} is {_article(kind)} {kind} joint; the paper's arm has only "
                "revolute joints")
    if len(chain) > MAX_JOINTS:
        raise BadInputError(f"{len(chain)} revolute joints between the base "
                            f"{shown(base.name())} and frame {shown(name)}, more than "
                            f"{MAX_JOINTS} (drake_aerial.bounds.MAX_JOINTS)")
    if not chain:
        raise BadInputError(f"no revolute joint between the base {shown(base.name())} and "
                            f"frame {shown(name)}; the arm needs at least one (n >= 1)")
    for body in bodies:
        if body.index() in on_chain or body.index() == world:
            continue
        joint = inboard[body.index()]
        if joint.type_name() != "weld":  # a joint the preparation could not weld
            raise BadInputError(
                f"joint {shown(joint.name())} ({joint.type_name()}) moves body "
                f"{shown(body.name())}, off the chain from {shown(base.name())} to frame "
                f"{shown(name)}; the paper's platform has no branch (a joint off the arm is "
                "welded when the file itself holds it)")
    for body in bodies:
        inertia = body.default_spatial_inertia()
        if body.default_mass() > 0 and not inertia.IsPhysicallyValid():
            raise BadInputError(
                f"body {shown(body.name())}: its mass and inertia are not physically valid "
                f"(Drake's SpatialInertia::IsPhysicallyValid): {one_line(inertia)}")
    return chain


def _add_actuators(plant: MultibodyPlant, chain: list) -> None:
    """One actuator per chain joint, as the generated model has (its effort unbounded);
    the file's own are kept when they add no reflected inertia."""
    actuated = {}
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        actuated[actuator.joint().index()] = actuator
    for joint in chain:
        actuator = actuated.get(joint.index())
        if actuator is None:
            plant.AddJointActuator(f"{joint.name()}_actuator", joint, math.inf)
        elif actuator.default_reflected_inertia() != 0.0:
            raise BadInputError(
                f"actuator {shown(actuator.name())} of joint {shown(joint.name())}: reflected "
                f"inertia {actuator.default_reflected_inertia():g} kg m^2 (rotor inertia times "
                "the gear ratio squared); the paper's model has none")


def _names(spec: ModelFile, chain: list) -> ModelNames:
    return ModelNames(base_body=spec.base_body,
                      joints=tuple(joint.name() for joint in chain),
                      links=tuple(joint.child_body().name() for joint in chain),
                      end_effector_frame=spec.end_effector_frame)


def _body(body, context, inertia) -> BodyGeometry:
    """The body's frame at q = 0 with the spatial inertia ``inertia`` (about its origin,
    in its frame: its own, or its group's composite)."""
    X_WB = body.body_frame().CalcPoseInWorld(context)
    com = inertia.get_com()
    about_com = inertia.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    return BodyGeometry(name=body.name(), mass=float(inertia.get_mass()),
                        R_WB=X_WB.rotation().matrix(), p_WB=X_WB.translation(),
                        com_B=np.asarray(com), inertia_B=np.asarray(about_com))


def _geometry(plant: MultibodyPlant, instance, spec: ModelFile, chain: list):
    """The chain's numbers at q = 0 (base frame at the world's origin), each arm body
    with the bodies welded to it lumped in; and the groups (``lumping.groups``)."""
    context = plant.CreateDefaultContext()
    base = plant.GetBodyByName(spec.base_body, instance)
    plant.SetFreeBodyPose(context, base, RigidTransform())
    for joint in chain:
        joint.set_angle(context, 0.0)
    found = lumping.groups(plant, instance, [base] + [joint.child_body() for joint in chain])

    def lumped(body) -> BodyGeometry:
        members = found[body.index()]
        return _body(body, context, lumping.composite(plant, context, body.index(), members))

    joints = []
    for joint in chain:
        X_WF = joint.frame_on_parent().CalcPoseInWorld(context)
        joints.append(JointGeometry(
            name=joint.name(), p_W=X_WF.translation(),
            axis_W=X_WF.rotation().matrix() @ np.asarray(joint.revolute_axis()),
            child=lumped(joint.child_body())))
    X_WE = plant.GetFrameByName(spec.end_effector_frame, instance).CalcPoseInWorld(context)
    geometry = ChainGeometry(
        base=lumped(base), joints=joints, end_effector_name=spec.end_effector_frame,
        R_WE=X_WE.rotation().matrix(), p_WE=X_WE.translation(), z1_perp=list(spec.z1_perp),
        angle_tolerance=float(spec.angle_tolerance),
        max_joint1_offset=float(spec.max_joint1_offset))
    return geometry, found
