"""Bodies welded to the arm, lumped for the controller's model.

Every body of the (prepared) plant is welded, directly or through other welds, to one
body of the arm: the base or a link moved by a chain joint (every other joint is a weld
once ``model.prepare`` has welded the joints off the arm). For the controller's
parameters each arm body takes the composite of its group exactly: mass, COM and
inertia of the rigid union, Drake's MultibodyPlant.CalcSpatialInertia at the
configuration given. A URDF's run plant merges the groups the same way
(``model.merging``); an SDFormat file's keeps the bodies (Drake handles the welds).
"""

from __future__ import annotations

from typing import NamedTuple

from pydrake.multibody.plant import MultibodyPlant


class Lump(NamedTuple):
    """A body with mass lumped into an arm body: (body, into, mass in kg)."""
    body: str
    into: str
    mass: float


def groups(plant: MultibodyPlant, instance, arm_bodies) -> dict:
    """{arm body index: [the indices of the bodies with mass welded to it, itself first
    when it has mass]}. ``arm_bodies``: the base and the chain joints' child bodies."""
    arm = {body.index() for body in arm_bodies}
    inboard = {}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        inboard[joint.child_body().index()] = joint
    found = {body.index(): [] for body in arm_bodies}
    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index)
        if body.default_mass() <= 0:
            continue
        into = index
        while into not in arm:  # up through the welds (no other joint is left off the arm)
            into = inboard[into].parent_body().index()
        found[into].append(index)
    for into, members in found.items():
        members.sort(key=lambda i: (i != into, int(i)))
    return found


def lumps(plant: MultibodyPlant, found: dict) -> list[Lump]:
    """The bodies with mass lumped into another (each group's members but the arm body)."""
    return [Lump(plant.get_body(i).name(), plant.get_body(into).name(),
                 float(plant.get_body(i).default_mass()))
            for into, members in found.items() for i in members if i != into]


def composite(plant: MultibodyPlant, context, into, members):
    """The group's spatial inertia about the arm body's origin, in its frame: the body's
    own (bit for bit) when nothing with mass is welded to it."""
    body = plant.get_body(into)
    if not members or list(members) == [into]:
        return body.default_spatial_inertia()
    return plant.CalcSpatialInertia(context, body.body_frame(), list(members))
