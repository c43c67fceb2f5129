"""Typed physical parameters of the aerial manipulator (base + n-link serial arm).

These dataclasses are the single source of truth: the SDFormat model, the flatness maps
and the controller's (perturbed) model are all made from them.
"""


import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from drake_aerial.bounds import MIN_MASS
from drake_aerial.model.inertia import check_inertia, inertia_matrix, scale_inertia
from drake_aerial.model.layouts import BODY_FACTORS, inertial_factors_layout
from drake_aerial.validation import BadInputError, check_count, check_positive

#: How far joint 1 may sit from the base COM (m) before the model is rejected.
JOINT1_OFFSET_TOLERANCE = 1e-12
#: How far from 1 the norm of an axis may be.
AXIS_NORM_TOLERANCE = 1e-9


@dataclass
class BaseParameters:
    # Mass of the floating base (kg).
    mass: float = 1.5
    # Moments of inertia (Ixx, Iyy, Izz) about the base COM, in the base frame (kg m^2):
    # the principal moments when inertia_products is zero.
    inertia: list[float] = field(
        default_factory=lambda: [0.0294853, 0.0636259, 0.0809362])
    # Products of inertia (Ixy, Ixz, Iyz) about the base COM, in the base frame (kg m^2):
    # the off-diagonal entries of the inertia matrix, as URDF and SDFormat give them.
    inertia_products: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    # Position of the base COM in the base frame, whose origin is joint 1 (m). The paper
    # requires joint 1 at the base COM, so anything but zero is rejected.
    com: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class LinkParameters:
    # Mass of the link (kg).
    mass: float = 0.1
    # Moments of inertia (Ixx, Iyy, Izz) about the link COM, in the link's frame (kg m^2):
    # the principal moments when inertia_products is zero. The link's frame has its
    # origin at its joint and is aligned with the base frame at r = 0.
    inertia: list[float] = field(default_factory=lambda: [1e-5, 1e-4, 1e-4])
    # Length of the link along its own x axis (m), when joint_offset is empty: the next
    # joint (or the end effector) sits at (length, 0, 0). With joint_offset given it is
    # only the length drawn.
    length: float = 0.1
    # Unit axis of the joint that moves this link, in the parent frame, which at r = 0
    # is aligned with the base frame.
    joint_axis: list[float] = field(default_factory=lambda: [0.0, -1.0, 0.0])
    # The next joint (for the last link: the end-effector frame's origin) from this
    # link's joint, in the link's frame (m); empty: (length, 0, 0).
    joint_offset: list[float] = field(default_factory=list)
    # The link's COM from its joint, in the link's frame (m); empty: half of the
    # offset to the next joint (mid-length).
    com: list[float] = field(default_factory=list)
    # Products of inertia (Ixy, Ixz, Iyz) about the link COM, in the link's frame
    # (kg m^2): the off-diagonal entries of the inertia matrix.
    inertia_products: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    def offset(self) -> np.ndarray:
        """The next joint (or the end effector) from this link's joint, link frame."""
        if len(self.joint_offset) == 0:
            return np.array([self.length, 0.0, 0.0])
        return np.asarray(self.joint_offset, dtype=float)

    def com_position(self) -> np.ndarray:
        """The link's COM from its joint, link frame."""
        if len(self.com) == 0:
            if len(self.joint_offset) == 0:
                return np.array([self.length / 2, 0.0, 0.0])
            return 0.5 * np.asarray(self.joint_offset, dtype=float)
        return np.asarray(self.com, dtype=float)

    def inertia_matrix(self) -> np.ndarray:
        """The 3 x 3 rotational inertia about the COM, link frame."""
        return inertia_matrix(self.inertia, self.inertia_products)

    def is_generated(self) -> bool:
        """Whether the link has the generated geometry: on its x axis, COM at mid-length,
        inertia principal in its frame."""
        return (len(self.joint_offset) == 0 and len(self.com) == 0
                and not any(float(x) != 0.0 for x in self.inertia_products))


@dataclass
class AerialManipulatorParameters:
    base: BaseParameters = field(default_factory=BaseParameters)
    # The arm, joint 1 first; at least one link.
    links: list[LinkParameters] = field(default_factory=list)
    # z1_perp: unit vector of the base frame, perpendicular to joint 1's axis z1; the base
    # force F0 is actuated in span(z1, z1_perp) only.
    z1_perp: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Magnitude of gravity (m/s^2), acting along -z of the world.
    gravity: float = 9.81
    # The end-effector frame's attitude in the last link's frame (roll, pitch, yaw in rad,
    # R = Rz(yaw) Ry(pitch) Rx(roll), as SDFormat and URDF poses): R_LE of eq. (12),
    # R_t = R1 Q_n R_LE. Its origin is the last link's joint_offset.
    end_effector_rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    # ----- derived quantities --------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.links)

    @property
    def z1(self) -> np.ndarray:
        return np.asarray(self.links[0].joint_axis, dtype=float)

    @property
    def total_mass(self) -> float:
        return self.base.mass + sum(link.mass for link in self.links)

    def axes(self) -> list[np.ndarray]:
        return [np.asarray(link.joint_axis, dtype=float) for link in self.links]

    def end_effector_rotation(self) -> np.ndarray:
        """R_LE: the end-effector frame's attitude in the last link's frame."""
        return rotation_from_rpy(self.end_effector_rpy)

    def is_generated(self) -> bool:
        """Whether the arm has the generated geometry (every link's, the end-effector frame
        at the last link's tip and aligned with it)."""
        return (all(link.is_generated() for link in self.links)
                and not any(float(x) != 0.0 for x in self.end_effector_rpy))

    def validate(self) -> "AerialManipulatorParameters":
        """Raises BadInputError with a one-line cause for a model the paper does not cover."""
        if len(self.links) < 1:
            raise BadInputError("the arm needs at least one link (n >= 1)")
        check_count(AerialManipulatorParameters, "links", self.links, "links")  # n joints
        bodies = [("base", self.base)] + [
            (f"links[{i}]", link) for i, link in enumerate(self.links)]
        for name, body in bodies:
            check_positive(f"{name}.mass", body.mass)
            if body.mass < MIN_MASS:
                raise BadInputError(f"{name}.mass={body.mass!r} is below {MIN_MASS:g} kg")
            _vector3(f"{name}.inertia", body.inertia)
            _vector3(f"{name}.inertia_products", body.inertia_products)
            check_inertia(f"{name}.inertia", body.inertia, body.inertia_products)
        com = _vector3("base.com", self.base.com)
        if np.linalg.norm(com) > JOINT1_OFFSET_TOLERANCE:
            raise BadInputError(
                f"joint 1 must sit at the base COM, but base.com={com.tolist()} m")
        for i, link in enumerate(self.links):
            if len(link.joint_offset) == 0:
                check_positive(f"links[{i}].length", link.length)
            else:
                _vector3(f"links[{i}].joint_offset", link.joint_offset)
                if not (math.isfinite(link.length) and link.length >= 0):
                    raise BadInputError(f"links[{i}].length={link.length!r} must be >= 0")
            if len(link.com) != 0:
                _vector3(f"links[{i}].com", link.com)
            _unit_vector(f"links[{i}].joint_axis", link.joint_axis)
        _vector3("end_effector_rpy", self.end_effector_rpy)
        z1_perp = _unit_vector("z1_perp", self.z1_perp)
        if abs(float(z1_perp @ self.z1)) > AXIS_NORM_TOLERANCE:
            raise BadInputError(
                f"z1_perp={list(self.z1_perp)} must be perpendicular to joint 1's axis "
                f"z1={list(self.links[0].joint_axis)}")
        check_positive("gravity", self.gravity)
        return self

    def scaled(self, factors) -> "AerialManipulatorParameters":
        """A copy with every mass and principal moment of inertia multiplied by a factor.

        ``factors`` lists, body by body (base, then links), (mass, Ixx, Iyy, Izz)
        (`model.layouts.inertial_factors_layout`). A body with products of inertia has
        its principal moments scaled about its unchanged principal axes, the three
        factors applying to the axes nearest x, y, z (`model.inertia.scale_inertia`).
        """
        factors = [float(f) for f in factors]
        layout = inertial_factors_layout(self.n)
        if len(factors) != layout.size:
            raise BadInputError(f"need {layout.size} inertial factors, got {len(factors)}")
        copy = dataclasses.replace(
            self, base=dataclasses.replace(self.base),
            links=[dataclasses.replace(link) for link in self.links])
        for name, body in zip(layout.names, [copy.base] + copy.links):
            f = layout.block(factors, name)
            body.mass = body.mass * float(BODY_FACTORS.block(f, "mass"))
            body.inertia, body.inertia_products = scale_inertia(
                body.inertia, body.inertia_products, BODY_FACTORS.block(f, "inertia"))
        return copy.validate()


def _vector3(name: str, value) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise BadInputError(f"{name}={value!r} must be a finite 3-vector")
    return v


def _unit_vector(name: str, value) -> np.ndarray:
    v = _vector3(name, value)
    if abs(np.linalg.norm(v) - 1.0) > AXIS_NORM_TOLERANCE:
        raise BadInputError(f"{name}={list(value)} must be a unit vector (norm "
                            f"{np.linalg.norm(v):.6g})")
    return v


def rotation_from_rpy(rpy) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll) (Drake's RollPitchYaw); the identity, exactly, at 0."""
    roll, pitch, yaw = (float(x) for x in rpy)
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [0.0 - sp, cp * sr, cp * cr]])


def paper_parameters() -> AerialManipulatorParameters:
    """The paper's two-joint example in Drake's z-up frames (docs/design.md §3)."""
    axis = [0.0, -1.0, 0.0]
    return AerialManipulatorParameters(
        base=BaseParameters(),
        links=[
            LinkParameters(mass=0.1, inertia=[0.00001992, 0.00022247, 0.0002224],
                           length=0.1634, joint_axis=axis),
            LinkParameters(mass=0.1, inertia=[0.00001868, 0.00040523, 0.00041661],
                           length=0.2205, joint_axis=axis),
        ],
    ).validate()


def three_joint_parameters() -> AerialManipulatorParameters:
    """A three-joint arm whose joints 2 and 3 have non-parallel axes (neither is z1)."""
    s = math.sqrt(0.5)
    return AerialManipulatorParameters(
        base=BaseParameters(),
        links=[
            LinkParameters(mass=0.1, inertia=[0.00001992, 0.00022247, 0.0002224],
                           length=0.1634, joint_axis=[0.0, -1.0, 0.0]),
            LinkParameters(mass=0.08, inertia=[0.00001, 0.00020, 0.00020],
                           length=0.15, joint_axis=[0.0, 0.0, 1.0]),
            LinkParameters(mass=0.06, inertia=[0.000008, 0.00012, 0.00012],
                           length=0.12, joint_axis=[s, 0.0, s]),
        ],
    ).validate()


SHIPPED_MODELS = {"paper": paper_parameters, "three_joint": three_joint_parameters}
