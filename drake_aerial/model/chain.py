"""From a model file's chain, as numbers, to the parameters the kernels take.

Pure math on what ``model.model_file`` reads from Drake's plant: every pose is the one of
the configuration q = 0 (base frame at the world's origin, aligned with it, every joint
at 0), so the base frame and the world coincide. Each link's parameters are given in its
parameter frame (docs/design.md, "Model files"): aligned with the base frame at q = 0,
its origin at its joint (link 1's at the origin of the controller's base frame C, on
joint 1's axis). The file's own link frames may sit and turn anywhere: their fixed pose
is absorbed. C is parallel to the file's base frame B, its origin the point of joint 1's
axis nearest the base COM (the COM itself when it is on the axis, the paper's class):
the controller's base has its COM at C, its mass and its inertia about its own COM. A link on the
generated geometry (the next joint on its +x axis, its COM at mid-length, no products
of inertia) reads back in the generated form, without joint_offset and com.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drake_aerial.bounds import MIN_MASS
from drake_aerial.model.inertia import check_inertia, moments_and_products
from drake_aerial.model.parameters import (
    AXIS_NORM_TOLERANCE, AerialManipulatorParameters, BaseParameters, LinkParameters)
from drake_aerial.validation import BadInputError

#: How far (m) joint 1's axis may pass from the base COM for C to be the COM itself (the
#: paper's class, read exactly); farther, C is the axis' nearest point (a representation
#: choice, not a refusal).
POSITION_TOLERANCE = 1e-9
#: Default of ModelFile.angle_tolerance (rad): files write angles to 4 decimals, an error
#: of up to 5e-5 rad per angle; two such angles in joint 1's frame turn z1 by up to 1e-4
#: (docs/user_guide.md, "A model file of your own").
ANGLE_TOLERANCE = 1e-4
#: Default of ModelFile.max_joint1_offset (m): how far joint 1's axis may pass from the
#: base COM (the controller's model moves the base COM onto the axis, and the weight's
#: moment about it is left to feedback).
MAX_JOINT1_OFFSET = 0.15
#: Round-off of the poses and inertias Drake composes at q = 0 (m; rotation entries;
#: products of inertia relative to the largest moment): within it a link frame is read as
#: aligned with the base, a product of inertia as 0, the next joint as on the link's x
#: axis, the COM as at mid-length and the end-effector frame as aligned with the last
#: link (the generated form, which reads back exactly). Anything larger is geometry.
ROUND_OFF = 1e-12
GUIDE = '(docs/user_guide.md, "A model file of your own")'
#: Significant digits the inertias and link geometry are rounded to: the file's decimals
#: come back from the round-off of Drake's parsing and of our arithmetic (inertias are
#: stored per unit mass about the body origin, lengths are differences of positions),
#: 1e-15 relative, far inside every tolerance above. Masses and axes are read exactly.
SIGNIFICANT_DIGITS = 15


def _read(x) -> float:
    """A number read from the plant, rounded to SIGNIFICANT_DIGITS."""
    return float(f"{float(x):.{SIGNIFICANT_DIGITS}g}")


@dataclass
class BodyGeometry:
    """A body with mass: its name, mass (kg), the pose of its frame (R_WB, p_WB) at
    q = 0, its COM in its frame (m) and its rotational inertia about the COM in its
    frame (3 x 3, kg m^2)."""
    name: str
    mass: float
    R_WB: np.ndarray
    p_WB: np.ndarray
    com_B: np.ndarray
    inertia_B: np.ndarray


@dataclass
class JointGeometry:
    """A revolute joint of the chain: its name, its position (m) and unit axis in the
    world at q = 0, and the link it moves."""
    name: str
    p_W: np.ndarray
    axis_W: np.ndarray
    child: BodyGeometry


@dataclass
class ChainGeometry:
    """The base, the chain's revolute joints (joint 1 first) and the end-effector
    frame's pose at q = 0."""
    base: BodyGeometry
    joints: list[JointGeometry]
    end_effector_name: str
    R_WE: np.ndarray
    p_WE: np.ndarray
    z1_perp: list[float]
    #: How far z1_perp may be from perpendicular to z1, and its norm from 1 (rad).
    angle_tolerance: float = ANGLE_TOLERANCE
    #: How far joint 1's axis may pass from the base COM (m).
    max_joint1_offset: float = MAX_JOINT1_OFFSET


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x + 0.0:.6g}" for x in np.asarray(v, float)) + ")"


def _inertia(what: str, body: BodyGeometry) -> tuple[list[float], list[float]]:
    """(moments, products) of the body's inertia about its COM in its parameter frame
    (aligned with the world at q = 0); products within ROUND_OFF of the largest moment
    are read as 0."""
    if body.mass < MIN_MASS:
        raise BadInputError(f"{what} {body.name!r}: mass {body.mass:g} kg; the paper's model "
                            f"needs every body of the chain to have a mass >= {MIN_MASS:g} kg")
    R = np.asarray(body.R_WB, float)
    if np.max(np.abs(R - np.eye(3))) <= ROUND_OFF:
        R = np.eye(3)
    inertia = R @ np.asarray(body.inertia_B, float) @ R.T
    scale = max(float(np.max(np.abs(np.diag(inertia)))), 1e-300)
    moments, products = moments_and_products(inertia)
    moments = [_read(x) for x in moments]
    if max(abs(x) for x in products) <= ROUND_OFF * scale:
        products = [0.0, 0.0, 0.0]
    else:
        products = [_read(x) for x in products]
    check_inertia(f"{what} {body.name!r}: moments", moments, products)
    return moments, products


def _end_effector_rpy(R) -> list[float]:
    """The end-effector frame's roll, pitch, yaw in the last link's parameter frame (the
    world at q = 0); zeros within ROUND_OFF of the identity."""
    R = np.asarray(R, float)
    if np.max(np.abs(R - np.eye(3))) <= ROUND_OFF:
        return [0.0, 0.0, 0.0]
    from pydrake.math import RollPitchYaw, RotationMatrix  # (Drake's conversion)
    return [float(x) for x in RollPitchYaw(RotationMatrix(R)).vector()]


def _link(joint: JointGeometry, origin, tip) -> LinkParameters:
    """Link parameters in the link's parameter frame, origin at ``origin`` (its joint),
    the next joint or the end effector at ``tip``."""
    tol = ROUND_OFF
    link = joint.child
    moments, products = _inertia("link", link)
    unit = np.asarray(joint.axis_W, float)
    if abs(np.linalg.norm(unit) - 1.0) > AXIS_NORM_TOLERANCE:
        raise BadInputError(f"joint {joint.name!r}: axis {_fmt(unit)} is not a unit vector")
    offset = np.asarray(tip, float) - np.asarray(origin, float)
    com = (np.asarray(link.p_WB, float) + np.asarray(link.R_WB, float) @ np.asarray(
        link.com_B, float) - np.asarray(origin, float))
    length = float(offset[0])
    on_axis = np.linalg.norm(offset[1:]) <= tol and length > tol
    joint_offset = [] if on_axis else [_read(x) for x in offset]
    if not on_axis:
        length = float(np.linalg.norm(offset))
    middle = offset / 2 if not on_axis else np.array([length / 2, 0.0, 0.0])
    com_field = [] if np.linalg.norm(com - middle) <= tol else [_read(x) for x in com]
    return LinkParameters(mass=float(link.mass), inertia=moments, length=_read(length),
                          joint_axis=[float(x) for x in unit], joint_offset=joint_offset,
                          com=com_field, inertia_products=products)


def controller_base_origin(chain: ChainGeometry) -> tuple[np.ndarray, float]:
    """(p_BC, d): the origin of the controller's base frame C in the base frame B (the
    world at q = 0) and the distance d (m) of the base COM from joint 1's axis. C is the
    COM when d <= POSITION_TOLERANCE, else the point of the axis nearest the COM; a
    BadInputError past ``chain.max_joint1_offset``."""
    base, first = chain.base, chain.joints[0]
    p_Wcom = np.asarray(base.p_WB) + np.asarray(base.R_WB) @ np.asarray(base.com_B)
    axis = np.asarray(first.axis_W, float)
    offset = p_Wcom - np.asarray(first.p_W)
    normal = offset - (offset @ axis) * axis
    distance = float(np.linalg.norm(normal))
    if distance <= POSITION_TOLERANCE:
        return p_Wcom, distance
    if distance > chain.max_joint1_offset:
        raise BadInputError(
            f"joint {first.name!r}: its axis passes {distance:.6g} m from the base COM, "
            f"beyond model_file.max_joint1_offset = {chain.max_joint1_offset:g} m (the "
            "controller's model moves the base COM onto the axis and leaves the weight's "
            f"moment to feedback) {GUIDE}")
    return p_Wcom - normal, distance


#: Within this (|z1_perp . z1| and |norm - 1|), z1_perp is taken as given: what a file
#: whose axes are exact leaves after Drake's rotations (rounding, ~1e-15), far inside
#: what the laws feel; a file written with rounded angles is corrected to exact.
EXACT_ORTHOGONALITY = 1e-9


def _z1_perp(chain: ChainGeometry, axis) -> list[float]:
    """z1_perp checked within chain.angle_tolerance (norm, and perpendicularity to z1),
    then made unit and exactly perpendicular (Gram-Schmidt) unless it is within
    EXACT_ORTHOGONALITY of that already."""
    tol = chain.angle_tolerance
    z1_perp = np.asarray(chain.z1_perp, float)
    if z1_perp.shape != (3,) or not np.all(np.isfinite(z1_perp)) or abs(
            np.linalg.norm(z1_perp) - 1.0) > tol:
        raise BadInputError(f"model_file.z1_perp={list(chain.z1_perp)} must be a unit "
                            f"3-vector of the base frame (norm within {tol:g})")
    along = float(z1_perp @ axis)
    if abs(along) > tol:
        raise BadInputError(
            f"model_file.z1_perp={list(chain.z1_perp)} is not perpendicular to z1 = "
            f"{_fmt(axis)}, the axis of joint {chain.joints[0].name!r} (|z1_perp . z1| = "
            f"{abs(along):.3g} > model_file.angle_tolerance = {tol:g})")
    if abs(along) > EXACT_ORTHOGONALITY or abs(float(np.linalg.norm(z1_perp)) - 1.0) > \
            EXACT_ORTHOGONALITY:
        z1_perp = z1_perp - along * axis
        z1_perp = z1_perp / np.linalg.norm(z1_perp)
    return [float(x) for x in z1_perp]


def parameters_from_chain(chain: ChainGeometry) -> AerialManipulatorParameters:
    """The parameters of the chain in the controller's base frame C
    (``controller_base_origin``), or a BadInputError naming the element outside the
    paper's class (or outside what this release takes), with the tolerance."""
    base = chain.base
    base_moments, base_products = _inertia("base body", base)
    p_WC, _ = controller_base_origin(chain)
    first = chain.joints[0]
    axis = np.asarray(first.axis_W, float)
    origins = [p_WC] + [np.asarray(joint.p_W, float) for joint in chain.joints[1:]]
    tips = origins[1:] + [np.asarray(chain.p_WE, float)]
    links = [_link(joint, origin, tip)
             for joint, origin, tip in zip(chain.joints, origins, tips)]
    parameters = AerialManipulatorParameters(
        base=BaseParameters(mass=float(base.mass), inertia=base_moments, com=[0.0, 0.0, 0.0],
                            inertia_products=base_products),
        links=links, z1_perp=_z1_perp(chain, axis),
        end_effector_rpy=_end_effector_rpy(chain.R_WE))
    return parameters.validate()
