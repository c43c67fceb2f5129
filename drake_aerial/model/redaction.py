"""Drake's (SDFormat's, tinyxml2's, xacro's) messages about a model file reduced to what
is safe to print: the file, the line, the kind of error, and the names the file declares.

Those parsers quote the files they read: an element's tag, an attribute's value, the
first element of a file that is not the kind expected (a ``model.config``, say), at
times cut short or lower-cased. A word of a message is replaced by "(not shown)" when it,
or a part of it between punctuation of four letters or more, occurs anywhere in a file
the model reaches (the model file, the files it includes, their ``model.config``, its
meshes, a package.xml or any file the message names), compared without case; unless the
whole word is one of the names the file declares (``name`` attributes, a joint's parent
and child, a mesh's file name; printed escaped and cut; a xacro expression is no name), a
word of the URDF and SDFormat vocabulary or of the parsers' own messages, or a small
integer (a line, a count). A path that exists on this machine is kept whole.
"""

from __future__ import annotations

import itertools
import os
import re
from pathlib import Path

from drake_aerial.model import file_checks
from drake_aerial.validation import BadInputError, MAX_SHOWN_NAME, escaped

HIDDEN = "(not shown)"
#: The longest message line kept (characters).
MAX_MESSAGE = 600
#: Bytes read of each other file a message may quote (a mesh, an included file).
_READ_BYTES = 1024 * 1024
#: Files looked into beside the model file (its includes and meshes).
_MAX_FILES = 64
_TOKEN = re.compile(r"[^\s'\"`<>=\[\](){},;:/\\|]+")
_PATH = re.compile(r"(?:file:)?/{1,3}[^\s\[\]'\"<>,;()]+")
#: The URDF and SDFormat vocabulary (tags, attributes, joint types) that Drake's
#: messages use as words of their own.
SAFE_WORDS = frozenset("""
robot link joint inertial mass inertia origin axis axis2 limit visual collision geometry
mesh box cylinder sphere capsule ellipsoid material color texture parent child dynamics
transmission actuator mimic safety_controller calibration frame model sdf world include
pose uri name type xyz rpy value lower upper effort velocity acceleration jerk damping
friction filename scale size radius length revolute revolute2 continuous prismatic fixed
floating planar ball universal screw gearbox weld drake:joint drake:ball_constraint ixx
ixy ixz iyy iyz izz version xml multiplier offset spring_stiffness spring_reference
stiffness dissipation reflected_inertia rotor_inertia gear_ratio hardwareinterface
mechanicalreduction plugin sensor package format
""".split())
#: Words of the parsers' own messages (tinyxml2, SDFormat, Drake's URDF parser, xacro,
#: expat): shown even when a file holds them too, as they say nothing of it.
PARSER_WORDS = frozenset("""
error errors warning element elements attribute attributes file files line lines column
unable find found read reading parse parsing parsed defined undefined child children
copying not the and for has have with must expected single got does contain contains tag
tags path invalid missing unknown value values type types number numbers string empty
text document declaration mismatch mismatched element_mismatch xml_error_parsing_text
xml_error_parsing xml_error_file_not_found xml_error_mismatched_element errorid
xmlelement xmltext failed failure only one two more than less least most into from
exist exists such directory specified required requires support supported unsupported
ignored ignoring already adding allowed because therefore connecting instance
obj stl dae gltf glb vtk mtl png urdf sdformat xacro yaml json float int str bool object
dictionary dict list key keys macro macros convert concatenate division zero syntax
""".split())
#: Parts of a word (between these characters) that are compared on their own.
_PIECES = re.compile(r"[._\-+@#$%&*!?~^]+")


def _tokens(text: str) -> set:
    return {t for t in _TOKEN.findall(text) if len(t) >= 3}


def _is_expression(value: str) -> bool:
    """A xacro expression or substitution (``${...}``, ``$(...)``): no name of the file."""
    return "${" in value or "$(" in value


class Redactor:
    """The text of the files a message may quote, and the names they declare."""

    def __init__(self):
        self.texts: list = []     # each file's text, lower-cased
        self.words: set = set()   # its words and their parts, lower-cased
        self.names: set = set()
        self._seen: set = set()

    def add_tree(self, root: file_checks.Element) -> None:
        for element in root.iter():
            for key, value in element.attributes.items():
                if key in file_checks.NAME_ATTRIBUTES and not _is_expression(value):
                    self.names |= _tokens(value) | {value}
            if element.tag in file_checks.NAME_ELEMENTS and not _is_expression(element.text):
                self.names |= _tokens(element.text) | {element.text.strip()}

    def add_text(self, text: str) -> None:
        """A text: every word of it, and the names of its tree when it is XML."""
        lower = text.lower()
        self.texts.append(lower)
        for token in _tokens(lower):
            self.words.add(token)
            self.words.update(_PIECES.split(token))
        try:
            self.add_tree(file_checks.parse(text, "text"))
        except BadInputError:
            pass

    def add_file(self, path: Path) -> None:
        """The first _READ_BYTES of a file (once; nothing if it cannot be read)."""
        key = os.path.realpath(path)
        if key in self._seen or len(self._seen) >= _MAX_FILES or not os.path.isfile(key):
            return
        self._seen.add(key)
        try:
            with open(key, "rb") as f:
                data = f.read(_READ_BYTES)
        except OSError:
            return
        self.add_text(data.decode("utf-8", errors="replace"))

    def add_referenced(self, text: str, folder: Path) -> None:
        """The files the text names by a local path (meshes, includes and the files of
        an included folder: its model.config and model files)."""
        root = None
        try:
            root = file_checks.parse(text, "text")
        except BadInputError:
            return
        for element in root.iter():
            values = [element.attributes.get("filename", "")]
            if element.tag == "uri":
                values.append(element.text.strip())
            for value in values:
                path = _local(value, folder)
                if path is None:
                    continue
                if path.is_dir():  # (a few of its entries: a folder may hold many)
                    for inner in sorted(itertools.islice(path.iterdir(), 64))[:8]:
                        self.add_file(inner)
                else:
                    self.add_file(path)

    def message(self, text: str) -> str:
        """``text`` on one line with every word of the files that is not a name, a word
        of the vocabulary or a small integer replaced by HIDDEN; existing paths kept."""
        text = " ".join(str(text).split())
        kept = []

        def keep_path(match):
            raw = match.group(0).rstrip(".:")
            candidate = re.sub(r":\d+$", "", raw[5:] if raw.startswith("file:") else raw)
            if os.path.exists("/" + candidate.lstrip("/")):
                kept.append(raw)
                return f"\0{len(kept) - 1}\0" + match.group(0)[len(raw):]
            return match.group(0)

        text = _PATH.sub(keep_path, text)

        def word(match):
            token = match.group(0)
            if token.startswith("\0") or (token.isdigit() and len(token) <= 6):
                return token
            if token in self.names:
                cut = MAX_SHOWN_NAME - 3
                return token if len(token) <= MAX_SHOWN_NAME else token[:cut] + "..."
            return HIDDEN if self._quotes(token) else token

        parts = re.split(r"(\0\d+\0)", text)
        text = "".join(part if re.fullmatch(r"\0\d+\0", part) else _TOKEN.sub(word, part)
                       for part in parts)
        text = re.sub(re.escape(HIDDEN) + r"(?:[\s._-]*" + re.escape(HIDDEN) + ")+", HIDDEN,
                      text)
        text = re.sub(r"\0(\d+)\0", lambda m: kept[int(m.group(1))], text)
        text = escaped(text)
        return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 3] + "..."


    def _quotes(self, token: str) -> bool:
        """Whether the word (or a part of it) may be a quote of a file read."""
        lower = token.lower()
        for part in [lower.strip("._-+@#$%&*!?~^"), *_PIECES.split(lower)]:
            if len(part) < 3 or part in SAFE_WORDS or part in PARSER_WORDS:
                continue
            if part in self.words or (len(part) >= 4 and any(part in t for t in self.texts)):
                return True
        return False


def _local(value: str, folder: Path) -> Path | None:
    """The local path a URL or path names (file://, absolute, or relative to the
    folder); None for a package:// or model:// URL or nothing."""
    value = value.strip()
    if not value or "://" in value and not value.startswith("file://"):
        return None
    value = value[len("file://"):] if value.startswith("file://") else value
    path = Path(value)
    return path if path.is_absolute() else folder / path


def redactor_for(path: Path, text: str | None, message: str = "",
                 files=()) -> Redactor:
    """A Redactor of the model file (``text``: its text as parsed, the file's own text
    as well), the files it names, ``files`` and the files ``message`` names."""
    redactor = Redactor()
    if text is not None:
        redactor.add_text(text)
        redactor.add_referenced(text, path.parent)
    redactor.add_file(path)
    try:
        own = file_checks.read_text(path)
    except BadInputError:
        own = ""
    redactor.add_referenced(own, path.parent)
    for extra in files:
        redactor.add_file(Path(extra))
    for match in _PATH.finditer(message):
        candidate = re.sub(r":\d+$", "", match.group(0).rstrip(".:"))
        candidate = candidate[5:] if candidate.startswith("file:") else candidate
        redactor.add_file(Path("/" + candidate.lstrip("/")))
    return redactor


def safe(message: str, path: Path, text: str | None = None, files=()) -> str:
    """Drake's ``message`` about the model file at ``path`` (``text``: its text as
    parsed, None: the file's), reduced to what is safe to print (module docstring);
    ``files``: other files the message may quote."""
    return redactor_for(path, text, message, files).message(message)
