"""A rotor platform read from a model file's rotor links: the file parsed as it is (its
rotor joints kept, no collision geometry), each rotor's position and thrust axis read
in the controller's base frame C (model.rotor_links), the thrust axes moved into
span(z1, z1_perp) within the file's angle tolerance (files write angles to 4 decimals).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import PackageMap
from pydrake.multibody.plant import MultibodyPlant

from drake_aerial.model import file_checks, packages
from drake_aerial.model.model_file import LoadedModel
from drake_aerial.model.parsing import add_models, kind_of
from drake_aerial.model.prepare import prepare
from drake_aerial.model.rotor_links import rotor_geometry
from drake_aerial.model.rotors import PlatformConfig
from drake_aerial.model.xacro_file import expand, is_xacro
from drake_aerial.validation import BadInputError


def _rotor_plant(loaded: LoadedModel) -> MultibodyPlant:
    """The file's plant with its joints as written (the rotor joints movable) and no
    collision geometry, finalized."""
    spec, path = loaded.model_file, Path(loaded.path)
    expanded = None
    if is_xacro(path):
        expanded = expand(path, spec.xacro_args,
                          packages.populate(PackageMap(), path, spec.package_paths))
    source = expanded if expanded is not None else file_checks.read_text(path)
    text = prepare(source, kind_of(path), path.parent, (), contact=False,
                   from_string=expanded is not None).text
    plant = MultibodyPlant(0.0)
    add_models(plant, path, text, spec.package_paths)
    plant.Finalize()
    return plant


def in_plane(directions: np.ndarray, z1, z1_perp, tolerance: float) -> np.ndarray:
    """Each unit direction moved into span(z1, z1_perp) (its normal part removed, then
    normalized), refused beyond ``tolerance`` (rad) out of the plane."""
    normal = np.cross(np.asarray(z1, float), np.asarray(z1_perp, float))
    normal /= np.linalg.norm(normal)
    out = []
    for i, d in enumerate(np.asarray(directions, float)):
        d = d / np.linalg.norm(d)
        tilt = float(np.arcsin(min(1.0, abs(d @ normal))))
        if tilt > tolerance:
            raise BadInputError(
                f"platform.rotor_links[{i}]: the thrust axis is {tilt:.3g} rad out of "
                f"span(z1, z1_perp), beyond model_file.angle_tolerance={tolerance:g} rad "
                "(the paper's base makes no force along z1 x z1_perp)")
        d = d - (d @ normal) * normal
        out.append(d / np.linalg.norm(d))
    return np.array(out)


def platform_from_file(platform: PlatformConfig, loaded: LoadedModel | None, z1,
                       z1_perp) -> PlatformConfig:
    """``platform`` with its rotors read from its ``rotor_links`` in the model file:
    positions in the controller's base frame C (its origin at ``loaded.p_BC`` in the
    base link's frame), thrust axes in span(z1, z1_perp). A platform that lists its
    rotors is returned as it is."""
    if not platform.rotor_links:
        return platform
    platform.check_links()
    if platform.rotors:
        raise BadInputError("platform: give either rotors or rotor_links, not both")
    if loaded is None:
        raise BadInputError("platform.rotor_links needs a model file (model: !ModelFile) "
                            "whose links they name")
    plant = _rotor_plant(loaded)
    context = plant.CreateDefaultContext()
    positions, directions = rotor_geometry(
        plant, context, loaded.names.base_body, platform.rotor_links,
        list(platform.rotor_axis) or "joint", X_BF=RigidTransform(np.array(loaded.p_BC)))
    directions = in_plane(directions, z1, z1_perp, loaded.model_file.angle_tolerance)
    return platform.with_rotors(positions, directions)


__all__ = ["in_plane", "platform_from_file"]
