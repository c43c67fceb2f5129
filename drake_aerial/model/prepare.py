"""The model file's text prepared for Drake's parser: an XML pass on the URDF or
SDFormat text, before the parse.

Why on the text: Drake registers a collision mesh's convex hull while it parses (a .dae
collision mesh fails there, before any API could take it out), and a parsed joint's
type cannot be changed; one prepared text also serves both plants (the check's and the
run's). The pass

- welds the joints named (the movable joints off the arm: rotors, passive links) at
  their zero position: their type becomes ``fixed``, the child keeps the pose it has at
  zero (URDF: the joint's origin; SDFormat: the model's poses); a URDF transmission or
  mimic of a welded joint is taken out with it;
- leaves out collision geometry: every one without contact, else the meshes Drake's
  contact cannot use (USABLE_MESHES);
- makes relative mesh paths absolute ``file://`` URLs (a parse from a string has no
  folder of its own; ``package://`` URLs resolve through the parser's package map).

The XML is read namespace-unaware (xml.dom's expat builder), as Drake's parser reads it:
a ``drake:`` element needs no xmlns declaration.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.dom import expatbuilder
from xml.parsers.expat import ExpatError

#: The mesh types Drake's contact takes (its convex hull, or a volume mesh).
USABLE_MESHES = (".obj", ".vtk", ".gltf")
_JOINT_CHILDREN_KEPT = ("parent", "child", "origin", "pose")


@dataclass(frozen=True)
class Prepared:
    """A prepared text (None: the file needs no change and is parsed as it is), and
    what the pass left out."""
    text: str | None
    left_out_collisions: int
    #: The extensions of the collision meshes left out as unusable (empty without contact).
    unusable: tuple[str, ...]


#: The characters an attribute's value keeps only as character references: written as
#: themselves, a parser reads each as a space (XML's attribute-value normalization).
_ATTRIBUTE_REFERENCES = {"\n": "&#10;", "\r": "&#13;", "\t": "&#9;"}


def to_xml(document) -> str:
    """The DOM as text that parses back to the same DOM: minidom's ``toxml`` writes a
    line break, carriage return or tab inside an attribute's value as itself, which a
    parser reads back as a space; here they are character references."""
    marks = {}
    for element in document.getElementsByTagName("*"):
        for name, value in list(element.attributes.items()):
            if any(c in value for c in _ATTRIBUTE_REFERENCES):
                for c in _ATTRIBUTE_REFERENCES:
                    if c in value:
                        if c not in marks:
                            marks[c] = _unused_mark(document, marks)
                        value = value.replace(c, marks[c])
                element.setAttribute(name, value)
    text = document.toxml()
    for c, mark in marks.items():
        text = text.replace(mark, _ATTRIBUTE_REFERENCES[c])
    return text


def _unused_mark(document, taken: dict) -> str:
    """A private-use character found nowhere in the document's text."""
    text = document.toxml()
    for code in range(0xE000, 0xF900):
        mark = chr(code)
        if mark not in text and mark not in taken.values():
            return mark
    raise ValueError("no private-use character left to mark an attribute's line break")


def parse_xml(text: str):
    """The DOM of the text, or None when it is not XML (Drake's parser then reports)."""
    try:
        return expatbuilder.parseString(text, namespaces=False)
    except (ExpatError, ValueError):
        return None


def _children(element, tag: str) -> list:
    return [node for node in element.childNodes
            if node.nodeType == node.ELEMENT_NODE and node.tagName == tag]


def _mesh_url(collision, kind: str) -> str | None:
    for geometry in _children(collision, "geometry"):
        for mesh in _children(geometry, "mesh"):
            if kind == "urdf":
                return mesh.getAttribute("filename")
            for uri in _children(mesh, "uri"):
                return "".join(node.data for node in uri.childNodes
                               if node.nodeType == node.TEXT_NODE).strip()
    return None


def _extension(url: str) -> str:
    return Path(url.split("?")[0]).suffix.lower()


def _links(root, kind: str) -> list:
    if kind == "urdf":
        return _children(root, "link")
    return list(root.getElementsByTagName("link"))


def _leave_out_collisions(root, kind: str, contact: bool) -> tuple[int, set]:
    count, unusable = 0, set()
    for link in _links(root, kind):
        for collision in _children(link, "collision"):
            url = _mesh_url(collision, kind)
            extension = _extension(url) if url else ""
            if contact and (url is None or extension in USABLE_MESHES):
                continue
            if contact:
                unusable.add(extension or "(no extension)")
            link.removeChild(collision)
            count += 1
    return count, unusable


def _joint_elements(root, kind: str) -> dict:
    if kind == "urdf":
        joints = _children(root, "joint") + _children(root, "drake:joint")
    else:
        joints = [joint for model in _children(root, "model")
                  for joint in _children(model, "joint")]
    return {joint.getAttribute("name"): joint for joint in joints}


def _weld(root, kind: str, names) -> list[str]:
    """Welds the named joints; returns the names not found in the text (an included
    model's: Drake then refuses the branch)."""
    elements = _joint_elements(root, kind)
    missing = []
    for name in names:
        joint = elements.get(name)
        if joint is None:
            missing.append(name)
            continue
        if kind == "urdf" and joint.tagName != "joint":
            joint.tagName = joint.nodeName = "joint"  # drake:joint: ball, universal, planar
        joint.setAttribute("type", "fixed")
        for node in list(joint.childNodes):
            if node.nodeType == node.ELEMENT_NODE and node.tagName not in _JOINT_CHILDREN_KEPT:
                joint.removeChild(node)
    if kind == "urdf":
        welded = set(names)
        for transmission in _children(root, "transmission"):
            if any(joint.getAttribute("name") in welded
                   for joint in transmission.getElementsByTagName("joint")):
                root.removeChild(transmission)
    return missing


def _absolute(url: str, folder: Path) -> str:
    if not url or "://" in url:
        return url
    path = Path(url)
    return (path if path.is_absolute() else folder / path).resolve().as_uri()


def _absolute_meshes(root, kind: str, folder: Path) -> None:
    if kind == "urdf":
        for tag in ("mesh", "texture"):
            for element in root.getElementsByTagName(tag):
                if element.hasAttribute("filename"):
                    element.setAttribute(
                        "filename", _absolute(element.getAttribute("filename"), folder))
        return
    for uri in root.getElementsByTagName("uri"):
        for node in uri.childNodes:
            if node.nodeType == node.TEXT_NODE and node.data.strip():
                node.data = _absolute(node.data.strip(), folder)


def prepare(text: str, kind: str, folder: Path, weld: tuple[str, ...], *,
            contact: bool, from_string: bool) -> Prepared:
    """The text with the joints ``weld`` welded and the collision geometry left out
    (module docstring). ``from_string``: the text is not the file's as it is on disk
    (xacro's expansion); else an unchanged text is returned as None (parse the file)."""
    document = parse_xml(text)
    if document is None:
        return Prepared(text if from_string else None, 0, ())
    root = document.documentElement
    if kind == "sdf":
        models = _children(root, "model")
        scope = models[0] if len(models) == 1 else root
    else:
        scope = root
    count, unusable = _leave_out_collisions(scope, kind, contact)
    missing = _weld(root, kind, weld)
    if count == 0 and len(missing) == len(weld) and not from_string:
        return Prepared(None, 0, ())
    _absolute_meshes(root, kind, folder)
    return Prepared(to_xml(document), count, tuple(sorted(unusable)))
