"""The shipped hexarotor arm (drake_aerial/models/hexarotor_arm) expanded for the tests:
its xacro through the xacro package, `$(find PKG)` resolved by Drake's PackageMap, into a
URDF in a test's folder; and a plain MultibodyPlant of it with the collisions left out
(its rotors' Collada meshes are not Drake's)."""

import contextlib
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import xacro
import xacro.substitution_args
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

import drake_aerial

FOLDER = Path(drake_aerial.__file__).parent / "models" / "hexarotor_arm"
XACRO = FOLDER / "urdf" / "hexarotor_arm.urdf.xacro"
PACKAGE = "drake_aerial_hexarotor_arm"
BASE = "base_link"
ROTOR_LINKS = [f"rotor_{i}" for i in range(6)]
ARM_JOINTS = ["shoulder", "elbow", "wrist_roll"]
#: Joint 1's axis in base_link's frame (the file's shoulder axis) and the second
#: direction of F0 the file is meant with.
Z1 = (0.0, 1.0, 0.0)
Z1_PERP = (0.0, 0.0, 1.0)
#: The xacro's arguments' defaults.
DEFAULTS = {"arm_length": 0.3, "rotor_tilt_deg": 55.0, "link1_length": 0.16,
            "link2_length": 0.14, "joint_damping": 0.01, "shoulder_offset": 0.04}


@contextlib.contextmanager
def _find_through(package_map: PackageMap):
    """xacro's `$(find PKG)` answered by ``package_map`` (xacro asks ament otherwise)."""
    module = xacro.substitution_args
    saved = module._eval_find
    module._eval_find = package_map.GetPath
    try:
        yield
    finally:
        module._eval_find = saved


def expand(folder: Path, **args) -> Path:
    """The xacro expanded with ``args`` (xacro:arg names) into folder/hexarotor_arm.urdf."""
    package_map = PackageMap.MakeEmpty()
    package_map.AddPackageXml(str(FOLDER / "package.xml"))
    with _find_through(package_map):
        document = xacro.process_file(str(XACRO),
                                      mappings={k: str(v) for k, v in args.items()})
    path = Path(folder) / "hexarotor_arm.urdf"
    path.write_text(document.toxml())
    return path


def without_collisions(path: Path) -> Path:
    """A copy of the URDF without its <collision> elements (beside it)."""
    tree = ElementTree.parse(path)
    for link in tree.getroot().iter("link"):
        for collision in link.findall("collision"):
            link.remove(collision)
    out = path.with_name(path.stem + "_visual.urdf")
    tree.write(out)
    return out


def plant_of(path: Path):
    """(finalized continuous MultibodyPlant, its default context) of a URDF, with a
    SceneGraph (the visual meshes are read)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    Parser(plant).AddModels(str(path))
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def hexarotor_plant(folder: Path, **args):
    """(plant, context, the expanded URDF's path) of the hexarotor, collisions left out."""
    path = expand(folder, **args)
    plant, context = plant_of(without_collisions(path))
    return plant, context, path
