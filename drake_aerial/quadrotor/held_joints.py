"""The joints the quadrotor baseline holds (pure math).

The baseline flies a planar arm: every joint about joint 1's axis u or against it
(reference.check_planar_arm). A joint out of that plane (a wrist that rolls about the
forearm, or any other axis) is held at a fixed angle instead: for the baseline's
reference it is locked, the bodies it moves joined rigidly to the link it hangs from at
that angle (``lock_joint``: mass, COM and inertia of the rigid union, exact), and the
arm that is left is planar. The joints are taken in order from joint 2: a joint whose
axis, as the joints held before it have turned it, is +-u (within the tolerance) is
flown, any other is held (``hold_out_of_plane``). The plant keeps every joint.

Locking joint k (0-based, k >= 1) at angle a turns link k's parameter frame by R =
Rot(axis_k, a) from its parent's: in the parent's frame link k's COM is o + R c_k (o:
the parent's offset to joint k), its inertia R I_k R^T, its tip o + R offset_k; every
later link's parameters (axis, offset, COM, inertia) are turned by R, and the
end-effector frame's attitude in the last link's becomes R R_LE, so that every body's
pose and the end effector's are the unlocked arm's at r_k = a.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from drake_aerial.math.jet import rotation_about_axis
from drake_aerial.model.inertia import moments_and_products
from drake_aerial.model.parameters import AerialManipulatorParameters, LinkParameters


@dataclass(frozen=True)
class HeldJoint:
    """Joint ``index`` (0-based: joint index + 1) held at ``angle`` (rad); ``axis``: its
    axis as the joints held before it leave it, in its parent's parameter frame."""
    index: int
    angle: float
    axis: tuple


@dataclass(frozen=True)
class HeldArm:
    """The planar arm the baseline flies: ``parameters`` (the flown joints only, joint 1
    first), the joints ``held`` and the indices (0-based) of the ``flown`` ones."""
    parameters: AerialManipulatorParameters
    held: tuple
    flown: tuple

    def all_joints(self, flown_values: np.ndarray) -> np.ndarray:
        """The n joints' array (last axis) of the flown joints' (derivatives stacked on
        the first axes): each held joint's angle inserted, its rates 0."""
        flown_values = np.asarray(flown_values, float)
        n = len(self.flown) + len(self.held)
        out = np.zeros(flown_values.shape[:-1] + (n,))
        out[..., list(self.flown)] = flown_values
        for joint in self.held:
            out[(0,) * (out.ndim - 1) + (joint.index,)] = joint.angle
        return out


def _shift(mass: float, d: np.ndarray) -> np.ndarray:
    """Steiner's term m (|d|^2 I - d d^T)."""
    return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def _turned(link: LinkParameters, R: np.ndarray) -> LinkParameters:
    """A later link's parameters with its frame turned by R."""
    moments, products = moments_and_products(R @ link.inertia_matrix() @ R.T)
    return dataclasses.replace(
        link, joint_axis=[float(x) for x in R @ np.asarray(link.joint_axis, float)],
        joint_offset=[float(x) for x in R @ link.offset()],
        com=[float(x) for x in R @ link.com_position()], inertia=moments,
        inertia_products=products)


def _rpy(R: np.ndarray) -> list[float]:
    """Roll, pitch, yaw of R (Drake's RollPitchYaw, exact at gimbal lock too)."""
    from pydrake.math import RollPitchYaw, RotationMatrix  # (Drake's conversion)
    return [float(x) for x in RollPitchYaw(RotationMatrix(R)).vector()]


def lock_joint(parameters: AerialManipulatorParameters, k: int,
               angle: float) -> AerialManipulatorParameters:
    """The arm with joint k (0-based, k >= 1) locked at ``angle``: links k-1 and k one
    rigid link (module docstring); n - 1 joints."""
    if not 1 <= k < parameters.n:
        raise ValueError(f"joint {k + 1} cannot be locked (joints 2..{parameters.n})")
    links = parameters.links
    parent, child = links[k - 1], links[k]
    R = rotation_about_axis(child.joint_axis, float(angle))  # the identity at 0, exactly
    o = parent.offset()
    c_parent, c_child = parent.com_position(), o + R @ child.com_position()
    mass = parent.mass + child.mass
    com = (parent.mass * c_parent + child.mass * c_child) / mass
    inertia = (parent.inertia_matrix() + _shift(parent.mass, c_parent - com)
               + R @ child.inertia_matrix() @ R.T + _shift(child.mass, c_child - com))
    moments, products = moments_and_products(inertia)
    tip = o + R @ child.offset()
    merged = dataclasses.replace(
        parent, mass=mass, inertia=moments, inertia_products=products,
        length=float(np.linalg.norm(tip)), joint_offset=[float(x) for x in tip],
        com=[float(x) for x in com])
    rpy = parameters.end_effector_rpy
    if angle != 0.0:
        rpy = _rpy(R @ parameters.end_effector_rotation())
    return dataclasses.replace(
        parameters, base=dataclasses.replace(parameters.base),
        links=[dataclasses.replace(link) for link in links[:k - 1]] + [merged]
        + [_turned(link, R) for link in links[k + 1:]],
        end_effector_rpy=[float(x) for x in rpy]).validate()


def in_plane(axis, u, tolerance: float) -> bool:
    """Whether ``axis`` is u or -u within ``tolerance``."""
    axis, u = np.asarray(axis, float), np.asarray(u, float)
    return min(np.linalg.norm(axis - u), np.linalg.norm(axis + u)) <= tolerance


def hold_out_of_plane(parameters: AerialManipulatorParameters, angles,
                      tolerance: float) -> HeldArm:
    """The planar arm of ``parameters`` (module docstring): each joint from joint 2 on
    whose axis is not +-u (joint 1's) within ``tolerance`` locked at ``angles[k]`` (its
    angle, 0-based joint index k; angles[0] is not read)."""
    u = parameters.axes()[0]
    current, held, flown = parameters, [], [0]
    position = 1   # joint k's index in ``current``
    for k in range(1, parameters.n):
        axis = current.axes()[position]
        if in_plane(axis, u, tolerance):
            flown.append(k)
            position += 1
            continue
        held.append(HeldJoint(index=k, angle=float(angles[k]),
                              axis=tuple(float(x) for x in axis)))
        current = lock_joint(current, position, float(angles[k]))
    return HeldArm(parameters=current, held=tuple(held), flown=tuple(flown))


__all__ = ["HeldArm", "HeldJoint", "hold_out_of_plane", "in_plane", "lock_joint"]
