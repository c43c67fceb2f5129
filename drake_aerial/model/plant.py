"""Adding the aerial manipulator to a MultibodyPlant, and reading its state in the
paper's terms (base pose, joints) from Drake's (quaternion, position, joints).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import ModelInstanceIndex

from drake_aerial.math.layout import Layout
from drake_aerial.math.so3 import rotation_from_quaternion
from drake_aerial.model import sdf
from drake_aerial.model.environment import EnvironmentConfig, add_environment
from drake_aerial.model.layouts import positions_layout, state_layout, velocities_layout
from drake_aerial.model.native_stderr import held_back
from drake_aerial.model.parameters import SHIPPED_MODELS, AerialManipulatorParameters
from drake_aerial.model.rotor_visuals import add_rotor_visuals
from drake_aerial.model.rotors import PlatformConfig
from drake_aerial.validation import BadInputError

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
PACKAGE_NAME = "drake_aerial"


def shipped_model_url(name: str) -> str:
    if name not in SHIPPED_MODELS:
        raise BadInputError(
            f"unknown model {name!r}; shipped models: {sorted(SHIPPED_MODELS)}")
    return f"package://{PACKAGE_NAME}/{name}.sdf"


def add_package(parser: Parser) -> None:
    package_map: PackageMap = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(MODELS_DIR / "package.xml"))


@dataclass(frozen=True)
class ModelNames:
    """The names, in the plant, of the base body, the chain's joints and links (joint 1
    first) and the end-effector frame: the generated model's (``generated``) or a model
    file's."""
    base_body: str
    joints: tuple[str, ...]
    links: tuple[str, ...]
    end_effector_frame: str

    @staticmethod
    def generated(n: int) -> "ModelNames":
        """The names of the generated SDFormat model (and the shipped ones) of n joints."""
        return ModelNames(sdf.BASE_BODY, tuple(sdf.joint_name(i) for i in range(1, n + 1)),
                          tuple(sdf.link_body_name(i) for i in range(1, n + 1)),
                          sdf.END_EFFECTOR_FRAME)


class ModelSource(Protocol):
    """What a model file gives a plant (``model.model_file.LoadedModel``)."""
    names: ModelNames

    def add_to(self, plant: MultibodyPlant, *, contact: bool = False
               ) -> ModelInstanceIndex: ...


def add_aerial_manipulator(plant: MultibodyPlant, parameters: AerialManipulatorParameters,
                           *, url: str | None = None) -> ModelInstanceIndex:
    """Adds the model; from ``url`` (a shipped ``package://`` model of exactly these
    parameters) or, for any other parameter set, from the generated SDFormat text.
    Sets the plant's gravity to the parameters' value. Does not finalize."""
    parameters.validate()
    parser = Parser(plant)
    add_package(parser)
    if url is not None:
        (instance,) = parser.AddModels(url=url)
    else:
        (instance,) = parser.AddModelsFromString(sdf.to_sdf(parameters), "sdf")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -parameters.gravity])
    return instance


def make_plant(parameters: AerialManipulatorParameters, *, url: str | None = None,
               time_step: float = 0.0) -> MultibodyPlant:
    """A finalized, continuous (by default) plant holding only the aerial manipulator."""
    plant = MultibodyPlant(time_step)
    add_aerial_manipulator(plant, parameters, url=url)
    plant.Finalize()
    return plant


def add_plant_with_scene_graph(builder, parameters: AerialManipulatorParameters, *,
                               url: str | None = None, model_file: ModelSource | None = None,
                               environment: EnvironmentConfig | None = None,
                               platform: PlatformConfig | None = None,
                               contact: bool = False, additions=()):
    """The aerial manipulator as a finalized, continuous plant registered with a SceneGraph
    (``AddMultibodyPlant``: systems named ``plant`` and ``scene_graph``), so that its
    visual geometry can be drawn (Meshcat). With ``model_file`` (a model file's
    ``LoadedModel``, whose parameters are ``parameters``) the plant is parsed from that
    file itself, with its collision geometry when there is ``contact`` (or an
    ``environment`` to touch). ``environment`` adds walls, pipes and a tool
    (``model.environment``; nothing when it is empty). ``platform`` draws its rotors on
    the base body (``model.rotor_visuals``: illustration only). Each of ``additions``,
    ``addition(plant, names)``, runs after those, before the plant is finalized (the
    closed loop's features add their world and visuals so). Returns (plant,
    scene_graph)."""
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    if model_file is None:
        add_aerial_manipulator(plant, parameters, url=url)
        names = ModelNames.generated(parameters.n)
    else:
        model_file.add_to(plant, contact=contact or (environment is not None
                                                     and environment.enabled))
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -parameters.gravity])
        names = model_file.names
    if environment is not None:
        add_environment(plant, environment, names.end_effector_frame)
    if platform is not None:
        add_rotor_visuals(plant, platform, names.base_body)
    for addition in additions:
        addition(plant, names)
    what = "the model" if model_file is None else f"model file {Path(model_file.path).name}"
    with held_back(what):  # (a mesh's reader may print)
        plant.Finalize()
    check_layout(plant, parameters.n, names)
    return plant, scene_graph


@dataclass(frozen=True)
class StateLayout:
    """Where the paper's quantities sit in the plant's q and v (a single free base):
    `model.layouts.positions_layout`, `velocities_layout` and `state_layout`."""
    n: int

    @property
    def positions(self) -> Layout:
        """q = [quaternion wxyz (4), p_WB (3), r (n)]."""
        return positions_layout(self.n)

    @property
    def velocities(self) -> Layout:
        """v = [w_WB_W (3), v_WB_W (3), rdot (n)]."""
        return velocities_layout(self.n)

    @property
    def size(self) -> int:
        """The length of the state x = (q, v)."""
        return state_layout(self.n).size

    def q(self, x) -> np.ndarray:
        """The positions of a state x (or of each row of a stack of states)."""
        return state_layout(self.n).block(x, "q")

    def v(self, x) -> np.ndarray:
        """The velocities of a state x (or of each row of a stack of states)."""
        return state_layout(self.n).block(x, "v")

    @staticmethod
    def make_q(R_WB, p_WB, r) -> np.ndarray:
        quaternion = RotationMatrix(np.asarray(R_WB)).ToQuaternion().wxyz()
        return np.concatenate([quaternion, np.asarray(p_WB, float), np.asarray(r, float)])

    @staticmethod
    def make_v(w_WB_W, v_WB_W, rdot) -> np.ndarray:
        return np.concatenate([np.asarray(w_WB_W, float), np.asarray(v_WB_W, float),
                               np.asarray(rdot, float)])

    def rotation(self, q) -> np.ndarray:
        """R_WB of the (normalised) base quaternion, as Drake's RotationMatrix gives it."""
        return rotation_from_quaternion(np.asarray(q)[self.positions.slice("quaternion_WB")])


def check_layout(plant: MultibodyPlant, n: int, names: ModelNames | None = None
                 ) -> StateLayout:
    """Checks that the (finalized) plant's state ordering is the one StateLayout assumes:
    q = (quaternion, p_WB, r1..rn), v = (w_WB, v_WB, rdot1..rdotn), and one actuator
    per joint, in joint order. Raises BadInputError naming the element."""
    layout = StateLayout(n)
    names = ModelNames.generated(n) if names is None else names
    base = plant.GetBodyByName(names.base_body)
    if (not base.is_floating_base_body() or len(plant.GetFloatingBaseBodies()) != 1
            or base.floating_positions_start() != 0 or not base.has_quaternion_dofs()):
        raise BadInputError(f"body {names.base_body!r} must be the plant's only free body, "
                            "a quaternion floating base first in q")
    positions, velocities = layout.positions.size, layout.velocities.size
    if plant.num_positions() != positions or plant.num_velocities() != velocities:
        raise BadInputError(f"the plant has {plant.num_positions()} positions and "
                            f"{plant.num_velocities()} velocities; a free base and {n} "
                            f"revolute joints have {positions} and {velocities}")
    joints_q, joints_v = layout.positions.slice("r"), layout.velocities.slice("rdot")
    for i, (position, velocity) in enumerate(zip(range(joints_q.start, joints_q.stop),
                                                 range(joints_v.start, joints_v.stop))):
        joint = plant.GetJointByName(names.joints[i])
        if joint.position_start() != position or joint.velocity_start() != velocity:
            raise BadInputError(f"joint {names.joints[i]!r} is not joint {i + 1} of the "
                                f"plant's state (q[{joint.position_start()}], expected "
                                f"q[{position}])")
    if plant.num_actuators() != n:
        raise BadInputError(f"the plant has {plant.num_actuators()} actuators; the arm "
                            f"takes one per joint, {n}")
    for i in range(n):
        actuator = plant.get_joint_actuator(plant.GetJointActuatorIndices()[i])
        if actuator.joint().name() != names.joints[i]:
            raise BadInputError(f"actuator {actuator.name()!r} is actuator {i + 1} but moves "
                                f"joint {actuator.joint().name()!r}, not joint "
                                f"{names.joints[i]!r}")
    return layout


def end_effector_pose(plant: MultibodyPlant, context,
                      names: ModelNames | None = None) -> RigidTransform:
    frame = sdf.END_EFFECTOR_FRAME if names is None else names.end_effector_frame
    return plant.GetFrameByName(frame).CalcPoseInWorld(context)
