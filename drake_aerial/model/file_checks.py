"""A model file read as hostile input, before Drake's parser sees it: a regular file, its
size bounded, its bytes decoded strictly as UTF-8, its XML well-formed (no entity
declared), its counts of bodies, joints and geometries bounded (drake_aerial.bounds), its
numbers finite and within bounds.MAX_MAGNITUDE (as a custom_model's), no kinematic loop,
and the joint limits that Drake would assert on (a lower limit above the upper, a
negative or NaN velocity limit) refused with the joint's name. Every refusal is one
BadInputError line naming the file and the line, never quoting the file's text (expat's
messages are a fixed vocabulary).

The tree read here (``Element``) also gives the names the file declares and the words
it holds, which ``model.redaction`` uses to reduce Drake's messages about the file to
what is safe to print.
"""

from __future__ import annotations

import math
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

from drake_aerial import bounds
from drake_aerial.validation import BadInputError, shown

#: The attributes and the elements (their text) whose values are names: the package
#: prints them (escaped and cut, ``validation.shown``) when a message is about them.
NAME_ATTRIBUTES = frozenset({"name", "link", "joint", "filename", "attached_to",
                             "relative_to", "canonical_link"})
NAME_ELEMENTS = frozenset({"uri", "parent", "child", "name", "attached_to"})
#: Elements not part of the model's tree (a URDF transmission names joints too).
_NOT_COUNTED_BELOW = frozenset({"transmission", "gazebo"})
_JOINTS = ("joint", "drake:joint")


class _Refused(Exception):
    pass


@dataclass
class Element:
    """An XML element: its tag, attributes, line, child elements and text."""
    tag: str
    attributes: dict
    line: int
    children: list = field(default_factory=list)
    text: str = ""

    def child(self, tag: str):
        return next((c for c in self.children if c.tag == tag), None)

    def iter(self):
        """Every element below and itself, depth first (no recursion)."""
        stack = [self]
        while stack:
            element = stack.pop()
            yield element
            stack.extend(reversed(element.children))


def decode(data: bytes, what: str) -> str:
    """The bytes as UTF-8 text, or a BadInputError naming the line of the first bad
    byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        column = error.start - (data.rfind(b"\n", 0, error.start) + 1) + 1
        raise BadInputError(f"{what}:{line}: not UTF-8 text (byte 0x{data[error.start]:02x} "
                            f"at column {column}); model files are read as UTF-8") from None


def read_text(path: Path, what: str | None = None) -> str:
    """The text of a model file (or of a file it includes): a regular file (a FIFO or a
    device is never opened for a blocking read), at most bounds.MAX_MODEL_FILE_BYTES,
    strict UTF-8."""
    what = str(path) if what is None else what
    limit = bounds.MAX_MODEL_FILE_BYTES
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as error:
        raise BadInputError(f"{what}: cannot be read ({error.strerror or error})") from None
    try:
        if not stat.S_ISREG(os.fstat(descriptor).st_mode):
            raise BadInputError(f"{what}: not a regular file")
        with os.fdopen(descriptor, "rb", closefd=False) as f:
            data = f.read(limit + 1)
    except OSError as error:
        raise BadInputError(f"{what}: cannot be read ({error.strerror or error})") from None
    finally:
        os.close(descriptor)
    if len(data) > limit:
        raise BadInputError(f"{what}: larger than {limit} bytes (drake_aerial.bounds."
                            "MAX_MODEL_FILE_BYTES)")
    return decode(data, what)


def parse(text: str, what: str) -> Element:
    """The element tree of the text, or a BadInputError with the line and expat's kind of
    error: not well-formed, nested deeper than bounds.MAX_MODEL_XML_DEPTH, or an entity
    declared (a model file is read without any)."""
    parser = expat.ParserCreate()
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    stack = [Element("", {}, 0)]
    texts = [[]]

    def start(tag, attributes):
        if len(stack) > bounds.MAX_MODEL_XML_DEPTH:
            raise _Refused(f"elements nested deeper than {bounds.MAX_MODEL_XML_DEPTH} "
                           "levels (drake_aerial.bounds)")
        element = Element(tag, attributes, parser.CurrentLineNumber)
        stack[-1].children.append(element)
        stack.append(element)
        texts.append([])

    def end(tag):
        stack.pop().text = "".join(texts.pop())

    def entity(*args):
        raise _Refused("an XML entity is declared (<!ENTITY>); model files are read "
                       "without entities")

    parser.StartElementHandler, parser.EndElementHandler = start, end
    parser.CharacterDataHandler = lambda data: texts[-1].append(data)
    parser.EntityDeclHandler = entity
    try:
        parser.Parse(text, True)
    except _Refused as error:
        raise BadInputError(f"{what}:{parser.CurrentLineNumber}: {error}") from None
    except expat.ExpatError as error:
        raise BadInputError(f"{what}:{error.lineno}: not well-formed XML "
                            f"({expat.errors.messages[error.code]}, column "
                            f"{error.offset + 1})") from None
    return stack[0].children[0]


def _counted(root: Element):
    """The elements of the model's tree (not those inside a transmission), in the
    file's order."""
    stack = [root]
    while stack:
        element = stack.pop()
        yield element
        if element.tag not in _NOT_COUNTED_BELOW:
            stack.extend(reversed(element.children))


def count(root: Element) -> dict:
    """{"bodies": k, "joints": k, "geometries": k} of a URDF or SDFormat tree (its
    includes not counted)."""
    counts = {"bodies": 0, "joints": 0, "geometries": 0}
    for element in _counted(root):
        if element.tag == "link":
            counts["bodies"] += 1
        elif element.tag in _JOINTS:
            counts["joints"] += 1
        elif element.tag in ("visual", "collision"):
            counts["geometries"] += 1
    return counts


def check_counts(counts: dict, what: str) -> None:
    """{"bodies": k, "joints": k, "geometries": k} within their bounds."""
    for key, bound in (("bodies", bounds.MAX_MODEL_BODIES),
                       ("joints", bounds.MAX_MODEL_JOINTS),
                       ("geometries", bounds.MAX_MODEL_GEOMETRIES)):
        if counts[key] > bound:
            raise BadInputError(f"{what}: {counts[key]} {key}, more than {bound} "
                                f"(drake_aerial.bounds.MAX_MODEL_{key.upper()})")


def _number(text) -> float | None:
    try:
        return float(str(text).strip())
    except ValueError:
        return None  # Drake's parser names what it cannot read


def _limits(joint: Element, kind: str):
    """(line, lower, upper, velocity) of each limit of the joint, as written (None:
    absent or not a number)."""
    if kind == "urdf":
        limit = joint.child("limit")
        if limit is not None:
            yield (limit.line, *(_number(limit.attributes[key])
                                 if key in limit.attributes else None
                                 for key in ("lower", "upper", "velocity")))
        return
    for axis in (joint.child("axis"), joint.child("axis2")):
        limit = axis.child("limit") if axis is not None else None
        if limit is not None:
            yield (limit.line, *(_number(limit.child(key).text)
                                 if limit.child(key) is not None else None
                                 for key in ("lower", "upper", "velocity")))


def _check_limits(joint: Element, kind: str, what: str) -> None:
    """What Drake asserts on (its Joint's lower <= upper) refused first, naming the
    joint."""
    name = shown(joint.attributes.get("name", ""))
    for line, lower, upper, velocity in _limits(joint, kind):
        for key, value in (("lower", lower), ("upper", upper), ("velocity", velocity)):
            if value is not None and math.isnan(value):
                raise BadInputError(f"{what}:{line}: joint {name}: its {key} limit is NaN")
        if lower is not None and upper is not None and lower > upper:
            raise BadInputError(f"{what}:{line}: joint {name}: its lower limit {lower:g} is "
                                f"above its upper limit {upper:g}")
        # SDFormat's velocity -1 means "no limit"; URDF's has no such value.
        if velocity is not None and velocity < 0 and not (kind == "sdf" and velocity == -1):
            raise BadInputError(f"{what}:{line}: joint {name}: its velocity limit "
                                f"{velocity:g} is negative (a velocity limit is |v|)")


LOOP = ("the paper's platform is a tree of bodies (Drake models a loop only through a "
        "constraint)")


def _link_of(joint: Element, key: str, kind: str) -> str | None:
    element = joint.child(key)
    if element is None:
        return None
    return element.attributes.get("link") if kind == "urdf" else element.text.strip()


def _check_tree(scope: Element, kind: str, what: str) -> None:
    """No kinematic loop among the joints of one model (URDF: the robot; SDFormat: each
    model): no link is the child of two joints, no chain of joints leads back."""
    inboard = {}
    for joint in scope.children:
        if joint.tag not in _JOINTS:
            continue
        parent, child = _link_of(joint, "parent", kind), _link_of(joint, "child", kind)
        if parent is None or child is None:
            continue  # Drake's parser names what is missing
        if child in inboard:
            raise BadInputError(
                f"{what}:{joint.line}: a kinematic loop: link {shown(child)} is the child of "
                f"two joints, {shown(inboard[child][0])} and "
                f"{shown(joint.attributes.get('name', ''))}; {LOOP}")
        inboard[child] = (joint.attributes.get("name", ""), parent, joint.line)
    for start in inboard:
        link, seen = start, []
        while link in inboard:
            if link in seen:
                names = ", ".join(shown(inboard[k][0]) for k in seen[seen.index(link):])
                raise BadInputError(f"{what}:{inboard[link][2]}: a kinematic loop: the joints "
                                    f"{names} lead from link {shown(link)} back to it; {LOOP}")
            seen.append(link)
            link = inboard[link][1]


#: Numbers of a model file held to bounds.MAX_MAGNITUDE and finite, as a custom_model's
#: are (masses, inertias, poses, axes, shapes, joint dynamics; not a joint's limits,
#: which SDFormat writes as 1e16 when there is none, and which are only reported):
#: URDF (element, attribute) pairs, and SDFormat elements whose text is numbers.
URDF_NUMBERS = frozenset({
    ("mass", "value"), ("origin", "xyz"), ("origin", "rpy"), ("axis", "xyz"),
    ("box", "size"), ("cylinder", "radius"), ("cylinder", "length"), ("sphere", "radius"),
    ("capsule", "radius"), ("capsule", "length"), ("mesh", "scale"),
    ("dynamics", "damping"), ("dynamics", "friction"),
    *(("inertia", key) for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))})
SDF_NUMBERS = frozenset({"mass", "ixx", "ixy", "ixz", "iyy", "iyz", "izz", "pose", "xyz",
                         "size", "radius", "length", "scale", "damping", "friction",
                         "spring_stiffness", "spring_reference"})
_OWNERS = ("link", "joint", "drake:joint", "model", "frame")


def _owned(root: Element):
    """(element, the nearest link, joint, model or frame holding it) of the tree."""
    stack = [(root, None)]
    while stack:
        element, owner = stack.pop()
        yield element, owner
        if element.tag in _NOT_COUNTED_BELOW:
            continue
        inner = element if element.tag in _OWNERS else owner
        stack.extend((child, inner) for child in reversed(element.children))


def _numbers_of(element: Element, kind: str):
    """(what, text) of each number list the element holds that the bound applies to."""
    if kind == "urdf":
        for key, value in element.attributes.items():
            if (element.tag, key) in URDF_NUMBERS:
                yield f"{element.tag} {key}", value
    elif element.tag in SDF_NUMBERS and not element.children:
        yield element.tag, element.text


def _check_numbers(root: Element, kind: str, what: str) -> None:
    """The numbers of URDF_NUMBERS and SDF_NUMBERS finite and within MAX_MAGNITUDE
    (beyond it products overflow within a step); a text that is not numbers is left to
    Drake's parser."""
    bound = bounds.MAX_MAGNITUDE
    for element, owner in _owned(root):
        for name, text in _numbers_of(element, kind):
            values = [_number(word) for word in str(text).split()]
            bad = [v for v in values if v is not None and not abs(v) <= bound]
            if bad:
                where = (f"{owner.tag.replace('drake:', '')} "
                         f"{shown(owner.attributes.get('name', ''))}: " if owner else "")
                problem = ("is not finite" if not math.isfinite(bad[0]) else
                           f"is beyond the bound {bound:g} of every number of a model "
                           "(drake_aerial.bounds.MAX_MAGNITUDE; products of such values "
                           "overflow)")
                raise BadInputError(f"{what}:{element.line}: {where}its {name} {bad[0]:g} "
                                    f"{problem}")


def _check_version(root: Element, kind: str, what: str) -> None:
    """SDFormat's version attribute is a version (N.N): SDFormat reads it as numbers."""
    version = root.attributes.get("version")
    if kind == "sdf" and root.tag == "sdf" and version is not None and \
            not re.fullmatch(r"\s*\d{1,3}\.\d{1,3}\s*", version):
        raise BadInputError(f"{what}:{root.line}: the <sdf> element's version is not a "
                            "version number (such as 1.9)")


def check_model(root: Element, kind: str, what: str) -> dict:
    """The version, counts, numbers, kinematic tree and joint limits of a URDF or
    SDFormat tree (module docstring); returns the counts."""
    _check_version(root, kind, what)
    counts = count(root)
    check_counts(counts, what)
    _check_numbers(root, kind, what)
    for element in _counted(root):
        if element.tag in _JOINTS:
            _check_limits(element, kind, what)
        if element.tag == ("robot" if kind == "urdf" else "model"):
            _check_tree(element, kind, what)
    return counts


def check_text(text: str, kind: str, what: str) -> Element:
    """``parse`` and ``check_model``: the tree of a model file's text."""
    root = parse(text, what)
    check_model(root, kind, what)
    return root
