"""Random model files of the real kind (seeded), written as URDF and as xacro, with the
numbers a test checks the loading against, computed here from what was written.

A file of the real kind, as others write them: the base link's frame off its COM and a
``base_link_inertia`` body (most of the mass) welded to it; an IMU link welded to the
base; four or six rotor links on continuous joints hanging from the base; an arm of n
revolute joints whose joint 1 is hung below the airframe, its axis 0 to 10 cm from the
lumped base COM; a 0.28 kg mounting plate welded to a link with a camera welded to the
plate; a passive cable guide on a revolute joint; a force sensor welded to the last link
and a gripper finger on a prismatic joint; joint damping (0.1 and 0.005 N m s/rad);
every angle written to 4 decimals (``rpy="1.5708 0 -3.1416"``); .dae visual meshes and
.dae, .obj and primitive collision geometry; transmissions of the arm's joints and of
one rotor. ``random_planar_real_file``: the same with a planar arm (every joint about the
base's y axis, or against it), the quadrotor baseline's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RollPitchYaw, RotationMatrix

from geometry_files import random_inertia, rotation

#: A tiny valid COLLADA file (Drake's illustration takes it; its contact does not) and
#: a tetrahedron as .obj (Drake's contact takes its convex hull).
DAE = ('<?xml version="1.0" encoding="utf-8"?>\n<COLLADA xmlns="http://www.collada.org/2005/'
       '11/COLLADASchema" version="1.4.1"><asset><unit name="meter" meter="1"/><up_axis>Z_UP'
       '</up_axis></asset></COLLADA>\n')
OBJ = "v 0 0 0\nv 0.02 0 0\nv 0 0.02 0\nv 0 0 0.02\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
#: Angles as files write them: right angles to 4 decimals (1.5708, 3.1416).
NICE_RPY = [(0, 0, 0), (math.pi / 2, 0, 0), (-math.pi / 2, 0, 0), (0, math.pi / 2, 0),
            (0, 0, math.pi / 2), (math.pi, 0, 0), (0, 0, -math.pi), (math.pi / 2, 0, math.pi)]
PACKAGE = "my_uav_description"


def four(x) -> float:
    """A number as a file writes it, to 4 decimals (the float the text parses to)."""
    return round(float(x), 4) + 0.0


def _v(values) -> str:
    return " ".join(repr(float(x)) for x in values)


@dataclass
class Body:
    """A link: its mass, COM and inertia (about the COM, in the link frame), and its pose
    in the base frame B at q = 0 (R_BL, p_BL), and the mesh files it draws with."""
    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    R_BL: np.ndarray
    p_BL: np.ndarray
    into: str          # the arm body it is lumped into


@dataclass
class RealFile:
    n: int
    seed: int
    urdf_parts: list = field(default_factory=list)   # (kind, text) in order
    bodies: dict = field(default_factory=dict)        # name -> Body
    chain: list = field(default_factory=list)         # the arm's joint names
    welded: list = field(default_factory=list)        # joints off the arm, not fixed
    damping: dict = field(default_factory=dict)       # chain joint -> b
    collisions: int = 0
    dae_collisions: int = 0
    z1: np.ndarray = None                             # joint 1's axis in B, as written
    z1_perp: list = field(default_factory=lambda: [0.0, 0.0, 1.0])
    joint1_offset: float = 0.0                        # the axis from the lumped base COM

    base_body = "base_link"
    end_effector_frame = "tool0"

    def base_com(self) -> tuple[float, np.ndarray]:
        """(mass, COM in B) of the bodies lumped into the base, in closed form."""
        members = [b for b in self.bodies.values() if b.into == self.base_body and b.mass > 0]
        mass = sum(b.mass for b in members)
        com = sum(b.mass * (b.p_BL + b.R_BL @ b.com) for b in members) / mass
        return mass, com

    def lumped(self) -> set:
        """{(body, into)} of the bodies with mass lumped into another."""
        return {(b.name, b.into) for b in self.bodies.values()
                if b.mass > 0 and b.name != b.into}


def _inertial(mass, com, inertia, rpy=(0, 0, 0)) -> str:
    entries = " ".join(f'i{a}="{float(inertia[i, j])!r}"' for a, (i, j) in zip(
        ("xx", "xy", "xz", "yy", "yz", "zz"), ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))))
    return (f'<inertial><origin xyz="{_v(com)}" rpy="{_v(rpy)}"/><mass value="{float(mass)!r}"'
            f'/><inertia {entries}/></inertial>')


def _mesh(kind: str, mesh: str) -> str:
    return f'<{kind}><geometry><mesh filename="@MESHES@/{mesh}"/></geometry></{kind}>'


class _Writer:
    def __init__(self, rng, real: RealFile):
        self.rng, self.real = rng, real

    def link(self, name, parent, joint, kind, xyz, rpy, *, mass, size, into,
             extra="", axis=(0, 0, 1), damping=0.0, limit=True, inertial_rpy=None):
        """A link and the joint holding it to ``parent`` (None: the base)."""
        rng, real = self.rng, self.real
        com = np.array([four(x) for x in rng.uniform(-0.3, 0.3, size=3) * size])
        rpy_in = inertial_rpy if inertial_rpy is not None else NICE_RPY[rng.integers(8)]
        rpy_in = [four(x) for x in rpy_in]
        inertia_in = random_inertia(rng, mass, size) if mass > 0 else np.zeros((3, 3))
        text = f'  <link name="{name}">'
        if mass > 0:
            text += _inertial(mass, com, inertia_in, rpy_in)
        text += extra + "</link>"
        real.urdf_parts.append(("link", text))
        R_in = rotation(rpy_in)
        inertia = R_in @ inertia_in @ R_in.T
        if parent is None:
            R_BL, p_BL = np.eye(3), np.zeros(3)
        else:
            rpy = [four(x) for x in rpy]
            P = real.bodies[parent]
            R_BL, p_BL = P.R_BL @ rotation(rpy), P.p_BL + P.R_BL @ np.asarray(xyz, float)
            body = f'<parent link="{parent}"/><child link="{name}"/><origin xyz="{_v(xyz)}" ' \
                   f'rpy="{_v(rpy)}"/>'
            if kind != "fixed":
                body += f'<axis xyz="{_v(axis)}"/>'
            if kind in ("revolute", "prismatic") and limit:
                body += '<limit lower="-2.5" upper="2.5" effort="20" velocity="5"/>'
            if damping:
                body += f'<dynamics damping="{float(damping)!r}" friction="0.0"/>'
            real.urdf_parts.append(("joint", f'  <joint name="{joint}" type="{kind}">{body}'
                                    "</joint>"))
        real.bodies[name] = Body(name, mass, com, inertia, R_BL, p_BL, into)
        return name


def _collision(real: RealFile, kind: str, what: str) -> str:
    """A collision element: a .dae or .obj mesh, or a box."""
    real.collisions += 1
    if kind == "dae":
        real.dae_collisions += 1
        return _mesh("collision", f"{what}.dae")
    if kind == "obj":
        return _mesh("collision", "part.obj")
    return '<collision><geometry><box size="0.04 0.04 0.04"/></geometry></collision>'


def _base(w: _Writer) -> None:
    rng, real = w.rng, w.real
    base = real.base_body
    w.link(base, None, None, None, None, None, mass=four(rng.uniform(0.2, 0.5)), size=0.3,
           into=base, extra=_mesh("visual", "base.dae") + _collision(real, "dae", "base"))
    w.link("base_link_inertia", base, "base_link_inertia_joint", "fixed",
           [four(x) for x in rng.uniform(-0.02, 0.02, size=3)], (0, 0, math.pi),
           mass=four(rng.uniform(1.0, 1.6)), size=0.4, into=base)
    w.link("imu_link", base, "imu_joint", "fixed", [0.01, -0.02, 0.03], (math.pi, 0, 0),
           mass=0.015, size=0.02, into=base)
    rotors = int(rng.choice([4, 6]))
    for i in range(rotors):
        angle = 2 * math.pi * (i + 0.5) / rotors
        xyz = [four(0.25 * math.cos(angle)), four(0.25 * math.sin(angle)), 0.06]
        kind = "box" if i % 2 else "dae"
        w.link(f"rotor_{i}", base, f"rotor_{i}_joint", "continuous", xyz, (0, 0, 0),
               mass=0.02, size=0.1, into=base, inertial_rpy=(0, 0, 0),
               extra=_mesh("visual", "rotor.dae") + _collision(real, kind, "rotor"))
        real.welded.append(f"rotor_{i}_joint")


def _joint1(w: _Writer, d: float, yaws=(0.0, math.pi / 2, math.pi, -math.pi / 2)
            ) -> tuple[list, list]:
    """Joint 1's origin and rpy: its axis (z of its frame, turned by a 4-decimal rpy
    whose yaw is one of ``yaws``) hung below the airframe, ``d`` from the lumped base
    COM."""
    rng, real = w.rng, w.real
    yaw = yaws[rng.integers(len(yaws))]
    rpy = [four(math.pi / 2), 0.0, four(yaw)]
    real.z1 = rotation(rpy) @ np.array([0.0, 0.0, 1.0])
    _, com = real.base_com()
    down = np.array([0.0, 0.0, -1.0])
    down = down - (down @ real.z1) * real.z1
    down /= np.linalg.norm(down)
    xyz = com + rng.uniform(-0.03, 0.03) * real.z1 + d * down
    real.joint1_offset = d
    return list(xyz), rpy


def _planar_joint(rng) -> tuple[list, list]:
    """Joint i >= 2 of a planar arm, in its parent link's frame (whose z is the arm's
    axis, to 4-decimal angles): anywhere in the plane and a little along the axis, the
    frame turned in the plane and flipped (the axis -u) on a coin toss."""
    xyz = [four(0.12 + 0.05 * rng.uniform()), four(rng.uniform(-0.04, 0.04)),
           four(rng.uniform(-0.02, 0.02))]
    return xyz, [four([0.0, math.pi][rng.integers(2)]), 0.0,
                 four(rng.uniform(-math.pi / 2, math.pi / 2))]


def _arm(w: _Writer, d: float, planar: bool = False) -> None:
    rng, real = w.rng, w.real
    parent = real.base_body
    n = real.n
    for i in range(1, n + 1):
        if i == 1:
            xyz, rpy = _joint1(w, d, (0.0, math.pi)) if planar else _joint1(w, d)
        elif planar:
            xyz, rpy = _planar_joint(rng)
        else:
            xyz, rpy = [four(0.12 + 0.05 * rng.uniform()), 0.0, four(rng.uniform(-0.02, 0.02))], \
                NICE_RPY[rng.integers(8)]
        damping = [0.1, 0.005, 0.0][(i + real.seed) % 3]
        name = f"link_{i}"
        collision = _collision(real, ["dae", "obj", "box"][i % 3], f"link_{i}")
        w.link(name, parent, f"joint_{i}", "revolute", xyz, rpy,
               mass=four(rng.uniform(0.08, 0.3)), size=0.12, into=name, damping=damping,
               extra=_mesh("visual", f"link_{i}.dae") + collision)
        real.chain.append(f"joint_{i}")
        real.damping[f"joint_{i}"] = damping
        parent = name
    mount = f"link_{int(rng.integers(1, real.n + 1))}"
    w.link("mount_plate", mount, "mount_plate_joint", "fixed", [0.05, 0.0, 0.03],
           (0, math.pi / 2, 0), mass=0.28, size=0.08, into=mount)
    w.link("camera_link", "mount_plate", "camera_joint", "fixed", [0.02, 0.01, 0.0],
           (-math.pi / 2, 0, -math.pi / 2), mass=0.04, size=0.03, into=mount)
    w.link("cable_guide", "link_1", "cable_guide_joint", "revolute", [0.03, 0.0, 0.0],
           (0, 0, 0), mass=0.01, size=0.02, into="link_1", limit=False)
    real.welded.append("cable_guide_joint")
    last = f"link_{real.n}"
    # A planar arm's sensor turns in the plane (about the link's z, the axis), and its
    # tool frame is the base's at q = 0 turned in the plane (about the base's y) by up to
    # 1 rad, as a 4-decimal rpy.
    sensor_rpy = (0, 0, four(rng.uniform(-1.0, 1.0))) if planar else (0, math.pi / 2, 0)
    w.link("ft_sensor", last, "ft_sensor_joint", "fixed", [0.1, 0.0, 0.0], sensor_rpy,
           mass=0.03, size=0.03, into=last)
    tool_rpy = (0, 0, math.pi / 2)
    if planar:
        R_BT = rotation([0.0, rng.uniform(-1.0, 1.0), 0.0])
        tool_rpy = [four(x) for x in RollPitchYaw(RotationMatrix(
            real.bodies["ft_sensor"].R_BL.T @ R_BT)).vector()]
    w.link(real.end_effector_frame, "ft_sensor", "tool0_joint", "fixed", [0.0, 0.0, 0.04],
           tool_rpy, mass=0.0, size=0.0, into=last)
    w.link("finger", real.end_effector_frame, "finger_joint", "prismatic", [0.0, 0.01, 0.02],
           (0, 0, 0), mass=0.02, size=0.03, into=last,
           extra=_collision(real, "dae", "finger"))
    real.welded.append("finger_joint")


def _transmission(joint: str) -> str:
    return (f'  <transmission name="{joint}_transmission"><type>transmission_interface/'
            f'SimpleTransmission</type><joint name="{joint}"><hardwareInterface>hardware_'
            f'interface/EffortJointInterface</hardwareInterface></joint><actuator name="'
            f'{joint}_motor"><mechanicalReduction>1</mechanicalReduction></actuator>'
            "</transmission>")


def random_planar_real_file(seed: int, n: int = 3, offset: float = 0.0) -> RealFile:
    """A random file of the real kind whose arm is planar (the quadrotor baseline's): its
    joints all about the base's y axis or against it, to the file's 4-decimal angles
    (joint 1's frame turned by (1.5708, 0, 0 or 3.1416)); link frames turned in the
    plane and flipped, joints off the plane's axis by up to 2 cm, off-axis COMs and
    products of inertia, the end-effector frame the base's turned in the plane (by up to
    1 rad about y); joint 1's axis
    ``offset`` from the lumped base COM (0: through it), the base link's frame off it."""
    rng = np.random.default_rng(seed)
    real = RealFile(n=n, seed=seed)
    w = _Writer(rng, real)
    _base(w)
    _arm(w, offset, planar=True)
    real.welded.sort()
    return real


def random_real_file(seed: int, n: int | None = None, offset: float | None = None) -> RealFile:
    """A random file of the real kind (module docstring); ``offset``: joint 1's axis
    from the lumped base COM (m), default random in 3.5 to 10 cm, or 0 on even seeds."""
    rng = np.random.default_rng(seed)
    n = 2 + seed % 3 if n is None else n
    if offset is None:
        offset = 0.0 if seed % 2 == 0 else float(rng.uniform(0.035, 0.10))
    real = RealFile(n=n, seed=seed)
    w = _Writer(rng, real)
    _base(w)
    _arm(w, offset)
    real.welded.sort()
    return real


def to_urdf(real: RealFile, meshes: str) -> str:
    """The URDF text, meshes at ``meshes`` (a folder path or URL)."""
    parts = [text for _, text in real.urdf_parts]
    parts += [_transmission(joint) for joint in real.chain] + [_transmission("rotor_0_joint")]
    text = "\n".join(['<?xml version="1.0"?>', '<robot name="uav_arm">', *parts, "</robot>", ""])
    return text.replace("@MESHES@", meshes)


def to_xacro(real: RealFile) -> str:
    """The same file as xacro: meshes under ``$(find my_uav_description)/meshes``, the
    mounting plate's mass a xacro argument ``plate_mass`` (default 0.28), the rotors
    made by a macro (called where the URDF has them: the same order of bodies)."""
    rotors = [text for _, text in real.urdf_parts if "rotor_" in text]
    parts, called = [], False
    for _, text in real.urdf_parts:
        if "rotor_" not in text:
            parts.append(text.replace('<mass value="0.28"/>',
                                      '<mass value="$(arg plate_mass)"/>'))
        elif not called:
            parts.append("  <xacro:rotors/>")
            called = True
    parts += [_transmission(joint) for joint in real.chain] + [_transmission("rotor_0_joint")]
    text = "\n".join(['<?xml version="1.0"?>',
                      '<robot name="uav_arm" xmlns:xacro="http://www.ros.org/wiki/xacro">',
                      '  <xacro:arg name="plate_mass" default="0.28"/>',
                      f'  <xacro:property name="mesh_dir" value="$(find {PACKAGE})/meshes"/>',
                      '  <xacro:macro name="rotors" params="">', *rotors,
                      "  </xacro:macro>", *parts, "</robot>", ""])
    return text.replace("@MESHES@", "${mesh_dir}")


def write_meshes(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    names = ["base", "rotor", "finger"] + [f"link_{i}" for i in range(1, 6)]
    for name in names:
        (folder / f"{name}.dae").write_text(DAE)
    (folder / "part.obj").write_text(OBJ)


def write_package(folder: Path) -> Path:
    """A ROS-style package folder (package.xml, meshes/); returns the folder."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "package.xml").write_text(
        f'<?xml version="1.0"?><package format="3"><name>{PACKAGE}</name><version>1.0.0'
        '</version><description>d</description><maintainer email="a@b.c">m</maintainer>'
        '<license>BSD</license></package>\n')
    write_meshes(folder / "meshes")
    return folder


def kernel_end_effector(parameters, q_C):
    """The end-effector pose of the controller's compiled geometry at q_C = (quaternion,
    p_WC, r): R_t = R_WB exp(r1 hat(z1)) Q_n R_LE, p_t = p_WC + R1 p_ee (eqs. (12)-(13))."""
    from drake_aerial.math.jet import rotation_about_axis
    from drake_aerial.math.so3 import TILT_MARGIN_MIN, rotation_from_quaternion
    from drake_aerial.model.geometry_kernels import arm_geometry, geometry_constants
    from drake_aerial.model.layouts import positions_layout, unpack_geometry
    n = parameters.n
    constants = geometry_constants(parameters, TILT_MARGIN_MIN)
    axes, offsets, coms, masses, R_LE, total_mass, z1, _, _, _ = unpack_geometry(
        constants, n)
    layout = positions_layout(n)
    r = layout.block(q_C, "r")
    Q, p_ee, _ = arm_geometry(r[1:].reshape(1, -1).copy(), axes, offsets, coms, masses,
                              total_mass)
    R1 = rotation_from_quaternion(layout.block(q_C, "quaternion_WB")) @ rotation_about_axis(
        z1, r[0])
    return R1 @ Q[0] @ R_LE, layout.block(q_C, "p_WB") + R1 @ p_ee[0]


def file_state(loaded, q_C, v_C):
    """The file's plant's (q, v) of the controller's state (q_C, v_C) in C: the same
    attitude, angular velocity and joints; p_WB = p_WC - R_WB p_BC (X_WB = X_WC X_CB, C
    parallel to B) and v_WB = v_WC - w x R_WB p_BC."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix
    from drake_aerial.model.layouts import positions_layout, velocities_layout
    n = loaded.parameters.n
    q, v = np.array(q_C, float), np.array(v_C, float)
    P, V = positions_layout(n), velocities_layout(n)
    wxyz = P.block(q, "quaternion_WB")
    R = RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz))).matrix()
    p_BC_W = R @ np.asarray(loaded.p_BC)
    q[P.slice("p_WB")] = P.block(q_C, "p_WB") - p_BC_W
    w = V.block(v_C, "w_WB_W")
    v[V.slice("v_WB_W")] = V.block(v_C, "v_WB_W") - np.cross(w, p_BC_W)
    return q, v, R
