"""The run's plant with each lumped group as one body: a URDF pass on the prepared text
after the groups are known (``model.lumping``).

Drake's MultibodyPlant gives every body, welded or not, its own mobilized body, and its
kinematics and dynamics take time in proportion to their number: the shipped hexarotor
file keeps 16 bodies where the same robot written lumped has 5, and each derivative of
the plant costs half as much again. Welded bodies move as one, so merging them is
exact: for every arm body (the base, a chain link) with bodies of mass welded to it,

- its inertial becomes the group's composite (``lumping.composite``: mass, COM and
  inertia about the COM, in the arm body's frame);
- every body welded to it (those without mass too) becomes a ``<frame>`` of the arm body
  at its pose there, under its own name (an end-effector link stays a frame of the
  name), its visuals and collisions move to the arm body at their poses there, and its
  link and joint are taken out;
- a joint whose parent was a merged body hangs from the arm body at the composed pose.

A group without a body of mass welded to it (a massless tool frame on a link) is left
as it is, and an SDFormat file keeps its bodies (its poses may be given relative to any
frame; its plant is the file's). The composed poses are written to 17 significant
digits; read back they differ from the welded chain's by round-off.
"""

from __future__ import annotations

from pydrake.math import RigidTransform, RollPitchYaw

from drake_aerial.model import lumping
from drake_aerial.model.prepare import parse_xml, to_xml


def _children(element, tag: str) -> list:
    return [node for node in element.childNodes
            if node.nodeType == node.ELEMENT_NODE and node.tagName == tag]


def _numbers(text: str) -> list[float]:
    return [float(x) for x in text.split()] if text and text.strip() else [0.0] * 3


def _origin_pose(element) -> RigidTransform:
    """X of an element's ``<origin xyz rpy>`` child (identity without one)."""
    for origin in _children(element, "origin"):
        return RigidTransform(RollPitchYaw(_numbers(origin.getAttribute("rpy"))),
                              _numbers(origin.getAttribute("xyz")))
    return RigidTransform()


def _set_pose(document, element, X: RigidTransform, *, on_element: bool = False) -> None:
    """Writes X as the element's ``<origin>`` child (or as its own xyz and rpy)."""
    xyz = " ".join(repr(float(x)) for x in X.translation())
    rpy = " ".join(repr(float(x)) for x in RollPitchYaw(X.rotation()).vector())
    if on_element:
        target = element
    else:
        origins = _children(element, "origin")
        target = origins[0] if origins else element.insertBefore(
            document.createElement("origin"), element.firstChild)
    target.setAttribute("xyz", xyz)
    target.setAttribute("rpy", rpy)


def _inertial(document, spatial_inertia):
    """An ``<inertial>`` of a spatial inertia about the body's origin in its frame."""
    com = spatial_inertia.get_com()
    inertia = spatial_inertia.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    element = document.createElement("inertial")
    origin = document.createElement("origin")
    origin.setAttribute("xyz", " ".join(repr(float(x)) for x in com))
    origin.setAttribute("rpy", "0 0 0")
    mass = document.createElement("mass")
    mass.setAttribute("value", repr(float(spatial_inertia.get_mass())))
    moments = document.createElement("inertia")
    for name, (i, j) in zip(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
                            ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
        moments.setAttribute(name, repr(float(inertia[i, j])))
    for child in (origin, mass, moments):
        element.appendChild(child)
    return element


def merged_bodies(plant, instance, arm_bodies, found: dict) -> dict:
    """{arm body index: [the indices of every other body welded to it]} for the arm
    bodies with a body of mass lumped into them (``found``: ``lumping.groups``)."""
    arm = {body.index() for body in arm_bodies}
    inboard = {plant.get_joint(index).child_body().index(): plant.get_joint(index)
               for index in plant.GetJointIndices(instance)}
    merged = {into: [] for into, members in found.items()
              if any(member != into for member in members)}
    for index in plant.GetBodyIndices(instance):
        into = index
        while into not in arm:
            into = inboard[into].parent_body().index()
        if index != into and into in merged:
            merged[into].append(index)
    return merged


def merge_urdf(text: str | None, plant, instance, arm_bodies, found: dict) -> str | None:
    """The prepared URDF ``text`` (module docstring) with each group of ``found`` merged
    into its arm body, as read from ``plant`` (finalized, parsed from a text with the
    same bodies); None when no group has a body of mass to merge."""
    merged = merged_bodies(plant, instance, arm_bodies, found)
    document = parse_xml(text) if text is not None and merged else None
    if document is None:
        return None
    root = document.documentElement
    context = plant.CreateDefaultContext()
    links = {link.getAttribute("name"): link for link in _children(root, "link")}
    joints = _children(root, "joint")
    hosts = {}   # merged body name -> (arm body name, X_AM)
    for into, members in merged.items():
        arm_body = plant.get_body(into)
        host = links[arm_body.name()]
        for old in _children(host, "inertial"):
            host.removeChild(old)
        host.insertBefore(_inertial(document, lumping.composite(
            plant, context, into, found[into])), host.firstChild)
        for index in members:
            body = plant.get_body(index)
            X_AM = plant.CalcRelativeTransform(context, arm_body.body_frame(),
                                               body.body_frame())
            hosts[body.name()] = (arm_body.name(), X_AM)
            link = links[body.name()]
            for tag in ("visual", "collision"):
                for element in _children(link, tag):
                    _set_pose(document, element, X_AM @ _origin_pose(element))
                    host.appendChild(element)
            frame = document.createElement("frame")
            frame.setAttribute("name", body.name())
            frame.setAttribute("link", arm_body.name())
            _set_pose(document, frame, X_AM, on_element=True)
            root.replaceChild(frame, link)
    removed = set()
    for joint in joints:
        (child,) = _children(joint, "child")
        (parent,) = _children(joint, "parent")
        if child.getAttribute("link") in hosts:
            removed.add(joint.getAttribute("name"))
            root.removeChild(joint)
        elif parent.getAttribute("link") in hosts:
            name, X_AM = hosts[parent.getAttribute("link")]
            _set_pose(document, joint, X_AM @ _origin_pose(joint))
            parent.setAttribute("link", name)
    for frame in _children(root, "frame"):
        if frame.getAttribute("link") in hosts and frame.getAttribute("name") not in hosts:
            name, X_AM = hosts[frame.getAttribute("link")]
            X_MF = RigidTransform(RollPitchYaw(_numbers(frame.getAttribute("rpy"))),
                                  _numbers(frame.getAttribute("xyz")))
            frame.setAttribute("link", name)
            _set_pose(document, frame, X_AM @ X_MF, on_element=True)
    for transmission in _children(root, "transmission"):
        if any(joint.getAttribute("name") in removed
               for joint in transmission.getElementsByTagName("joint")):
            root.removeChild(transmission)
    return to_xml(document)


__all__ = ["merge_urdf", "merged_bodies"]
