"""Drawing a rotor platform: for each rotor, a thin disc whose axis is the rotor's thrust
direction, at its position, colored by its spin, and an arm from the base's origin to it,
all on the base body (whose frame is the rotor positions' frame). Illustration role only:
no mass, no proximity, no perception, so the dynamics and contact are those without them.
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Cylinder, GeometryInstance, IllustrationProperties, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from drake_aerial.model.rotors import PlatformConfig

#: Spin +1 (counter-clockwise about the thrust direction) and -1.
CCW_RGBA = Rgba(0.15, 0.65, 0.25, 0.85)
CW_RGBA = Rgba(0.85, 0.3, 0.15, 0.85)
ARM_RGBA = Rgba(0.3, 0.3, 0.3, 1.0)
#: A disc's radius: this share of the distance to the nearest other rotor (discs do not
#: overlap), at most MAX_DISC_RADIUS.
DISC_SHARE = 0.4
MAX_DISC_RADIUS = 0.15   # m
DISC_THICKNESS = 0.005   # m
ARM_RADIUS = 0.006       # m


def disc_radius(platform: PlatformConfig) -> float:
    """The discs' common radius (m)."""
    p = platform.positions()
    gaps = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    gaps = gaps[~np.eye(len(p), dtype=bool) & (gaps > 0)]
    nearest = gaps.min() if gaps.size else MAX_DISC_RADIUS / DISC_SHARE
    return float(min(MAX_DISC_RADIUS, DISC_SHARE * nearest))


def disc_pose(position, direction) -> RigidTransform:
    """X_BG of a rotor's disc: its z axis (a Cylinder's axis) along ``direction``, its
    centre at ``position``."""
    return RigidTransform(RotationMatrix.MakeFromOneVector(np.asarray(direction, float), 2),
                          np.asarray(position, float))


def _illustration(rgba: Rgba) -> IllustrationProperties:
    properties = IllustrationProperties()
    properties.AddProperty("phong", "diffuse", rgba)
    return properties


def add_rotor_visuals(plant, platform: PlatformConfig, base_body_name: str) -> list:
    """Registers the discs ("rotor_<i>_disc") and arms ("rotor_<i>_arm"; none for a rotor
    at the origin) on the (not yet finalized) plant's base body, illustration only.
    Returns the discs' GeometryIds, rotor order."""
    base = plant.GetBodyByName(base_body_name)
    radius = disc_radius(platform)
    discs = []
    for i, rotor in enumerate(platform.rotors):
        disc = GeometryInstance(disc_pose(rotor.position, rotor.direction),
                                Cylinder(radius, DISC_THICKNESS), f"rotor_{i}_disc")
        disc.set_illustration_properties(_illustration(CCW_RGBA if rotor.spin > 0
                                                       else CW_RGBA))
        discs.append(plant.RegisterVisualGeometry(base, disc))
        p = np.asarray(rotor.position, float)
        length = float(np.linalg.norm(p))
        if length > 0.0:
            arm = GeometryInstance(
                RigidTransform(RotationMatrix.MakeFromOneVector(p / length, 2), 0.5 * p),
                Cylinder(ARM_RADIUS, length), f"rotor_{i}_arm")
            arm.set_illustration_properties(_illustration(ARM_RGBA))
            plant.RegisterVisualGeometry(base, arm)
    return discs


__all__ = ["add_rotor_visuals", "disc_pose", "disc_radius"]
