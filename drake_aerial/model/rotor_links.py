"""A platform's rotor geometry read from a model's rotor links.

``rotor_geometry`` reads, from a finalized MultibodyPlant at a context, each rotor link's
frame origin in the base body's frame (the rotor's position) and its thrust direction:
the axis of the revolute (continuous) joint that holds the link (``axis="joint"``), or a
given axis in the rotor link's frame. A rotor link must be rigidly attached to the base
(welds only between them) or held to it by that one revolute joint. A plant whose rotor
joints are welded has lost their axes: read it with an explicit axis (the file's rotor
frames usually have it along z, ``[0, 0, 1]``), or read the geometry from a parse that
keeps the joints (the geometry does not depend on a rotor's spin angle when its frame's
origin is on its axis, as a URDF link's always is).

The platform's positions are in its base frame: for a base body whose frame is off the
centre of mass the platform is taken about (a file's base link off the lumped COM), give
that frame's pose ``X_BF`` in the base body's frame. ``platform_from_links`` fills a
PlatformConfig's ``rotors`` from its ``rotor_links``.
"""

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant

from drake_aerial.model.rotors import PlatformConfig
from drake_aerial.validation import BadInputError, one_line

#: The shortest axis taken as a direction (its norm; shorter: a zero axis).
AXIS_NORM_MIN = 1e-12


def _body(plant: MultibodyPlant, name: str, what: str):
    if not isinstance(name, str) or not plant.HasBodyNamed(name):
        raise BadInputError(f"{what}={name!r}: no such link in the model")
    try:
        return plant.GetBodyByName(name)
    except RuntimeError as error:  # the name in several model instances
        raise BadInputError(f"{what}={name!r}: {one_line(error)}") from None


def _inboard_joints(plant: MultibodyPlant) -> dict:
    """Each body's joint to its parent, by the body's index."""
    joints = (plant.get_joint(index) for index in plant.GetJointIndices())
    return {joint.child_body().index(): joint for joint in joints}


def _unit(axis, what: str) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    if axis.shape != (3,) or not np.all(np.isfinite(axis)):
        raise BadInputError(f"{what}={axis.tolist()!r} must be a finite 3-vector")
    norm = float(np.linalg.norm(axis))
    if norm < AXIS_NORM_MIN:
        raise BadInputError(f"{what}={axis.tolist()!r} is a zero axis; the thrust "
                            "direction needs a non-zero one")
    return axis / norm


def _rotor_joint(plant, link, base, rigid: set, inboard: dict, what: str):
    """The revolute joint holding ``link`` to the base's rigid body, or None when the link
    is welded to it."""
    if link.index() == base.index():
        raise BadInputError(f"{what}={link.name()!r} is the base body itself")
    if link.index() in rigid:
        return None
    joint = inboard.get(link.index())
    if joint is None:  # not in the plant's tree (Drake gives free bodies a joint)
        raise BadInputError(f"{what}={link.name()!r} is a free body, not attached to the "
                            f"base {base.name()!r}")
    if joint.type_name() != "revolute" or joint.parent_body().index() not in rigid:
        raise BadInputError(
            f"{what}={link.name()!r} is neither rigidly attached to the base "
            f"{base.name()!r} nor held to it by one revolute joint: its joint "
            f"{joint.name()!r} ({joint.type_name()}) holds it to body "
            f"{joint.parent_body().name()!r}")
    for other in inboard.values():
        if other.parent_body().index() == link.index() and other.type_name() != "weld":
            raise BadInputError(
                f"{what}={link.name()!r} is not a rotor: joint {other.name()!r} "
                f"({other.type_name()}) moves body {other.child_body().name()!r} on it")
    return joint


def rotor_geometry(plant: MultibodyPlant, context, base_body: str, rotor_links: list[str],
                   axis: str | list[float] = "joint", *,
                   X_BF: RigidTransform | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3), unit thrust directions (N, 3)) of the rotor links, in the base
    body's frame B (or in the frame F of pose ``X_BF`` in B, e.g. one at the base COM), at
    the plant's ``context``. ``axis``: "joint" (each link's revolute joint axis) or a
    3-vector in every rotor link's frame."""
    if not plant.is_finalized():
        raise BadInputError("rotor_geometry needs a finalized MultibodyPlant")
    base = _body(plant, base_body, "base_body")
    if isinstance(axis, str):
        if axis != "joint":
            raise BadInputError(f"axis={axis!r} must be 'joint' (the rotor joints' axes) "
                                "or a 3-vector in the rotor link's frame")
        given = None
    else:
        given = _unit(axis, "platform.rotor_axis")
    rigid = {body.index() for body in plant.GetBodiesWeldedTo(base)}
    inboard = _inboard_joints(plant)
    X_FB = RigidTransform() if X_BF is None else X_BF.inverse()
    positions, directions = [], []
    for i, name in enumerate(rotor_links):
        what = f"platform.rotor_links[{i}]"
        link = _body(plant, name, what)
        joint = _rotor_joint(plant, link, base, rigid, inboard, what)
        X_FL = X_FB @ plant.CalcRelativeTransform(context, base.body_frame(),
                                                  link.body_frame())
        if given is not None:
            direction = X_FL.rotation() @ given
        elif joint is None:
            raise BadInputError(
                f"{what}={name!r} is welded to the base {base.name()!r}: it has no joint "
                "axis; give platform.rotor_axis (the thrust axis in the rotor link's frame)")
        else:
            R_FM = X_FB.rotation() @ plant.CalcRelativeRotationMatrix(
                context, base.body_frame(), joint.frame_on_child())
            direction = R_FM @ _unit(joint.revolute_axis(), f"joint {joint.name()!r} axis")
        positions.append(X_FL.translation())
        directions.append(direction)
    return np.array(positions).reshape(-1, 3), np.array(directions).reshape(-1, 3)


def platform_from_links(platform: PlatformConfig, plant: MultibodyPlant, context,
                        base_body: str, *, X_BF: RigidTransform | None = None
                        ) -> PlatformConfig:
    """``platform`` with its ``rotors`` read from its ``rotor_links`` (and
    ``rotor_axis``) in the plant: an ordinary platform."""
    platform.check_links()
    if platform.rotors:
        raise BadInputError("platform: give either rotors or rotor_links, not both")
    positions, directions = rotor_geometry(plant, context, base_body, platform.rotor_links,
                                           list(platform.rotor_axis) or "joint", X_BF=X_BF)
    return platform.with_rotors(positions, directions)


__all__ = ["platform_from_links", "rotor_geometry"]
