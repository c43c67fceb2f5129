"""Drake's (SDFormat's, tinyxml2's, xacro's) messages about a model file reduced to what
is safe to print: the file, the line, the kind of error, and the names the file declares.

Those parsers quote the files they read: an element's tag, an attribute's value, the
first element of a file that is not the kind expected (a ``model.config``, say). A word
of a message that is a word of a file the model reaches (the model file, the files it
includes, their ``model.config``, its meshes, a package.xml the message names) is
replaced by "(not shown)", unless it is one of the names the file declares (``name``
attributes, a joint's parent and child, a mesh's file name; printed escaped and cut), a
word of the URDF and SDFormat vocabulary, or a small integer (a line, a count). A path
that exists on this machine is kept whole.
"""

from __future__ import annotations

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
robot link joint inertial mass inertia origin axis limit visual collision geometry mesh
box cylinder sphere capsule ellipsoid material color texture parent child dynamics
transmission actuator mimic safety_controller calibration frame model sdf world include
pose uri name type xyz rpy value lower upper effort velocity damping friction filename
scale size radius length revolute continuous prismatic fixed floating planar ball
universal screw weld drake:joint drake:ball_constraint ixx ixy ixz iyy iyz izz version
xml
""".split())


def _tokens(text: str) -> set:
    return {t for t in _TOKEN.findall(text) if len(t) >= 3}


class Redactor:
    """The words of the files a message may quote, and the names they declare."""

    def __init__(self):
        self.words: set = set()
        self.names: set = set()
        self._seen: set = set()

    def add_tree(self, root: file_checks.Element) -> None:
        for element in root.iter():
            self.words.add(element.tag)
            self.words |= _tokens(element.text)
            for key, value in element.attributes.items():
                self.words.add(key)
                self.words |= _tokens(value)
                if key in file_checks.NAME_ATTRIBUTES:
                    self.names |= _tokens(value) | {value}
            if element.tag in file_checks.NAME_ELEMENTS:
                self.names |= _tokens(element.text) | {element.text.strip()}

    def add_text(self, text: str) -> None:
        """A text: its tree when it is XML, else every word of it."""
        try:
            self.add_tree(file_checks.parse(text, "text"))
        except BadInputError:
            self.words |= _tokens(text)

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
                if path.is_dir():
                    for inner in sorted(path.iterdir())[:8]:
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
            if token.startswith("\0") or token not in self.words or token in SAFE_WORDS \
                    or (token.isdigit() and len(token) <= 6):
                return token
            if token in self.names:
                cut = MAX_SHOWN_NAME - 3
                return token if len(token) <= MAX_SHOWN_NAME else token[:cut] + "..."
            return HIDDEN

        parts = re.split(r"(\0\d+\0)", text)
        text = "".join(part if re.fullmatch(r"\0\d+\0", part) else _TOKEN.sub(word, part)
                       for part in parts)
        text = re.sub(re.escape(HIDDEN) + r"(?:[\s._-]*" + re.escape(HIDDEN) + ")+", HIDDEN,
                      text)
        text = re.sub(r"\0(\d+)\0", lambda m: kept[int(m.group(1))], text)
        text = escaped(text)
        return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 3] + "..."


def _local(value: str, folder: Path) -> Path | None:
    """The local path a URL or path names (file://, absolute, or relative to the
    folder); None for a package:// or model:// URL or nothing."""
    value = value.strip()
    if not value or "://" in value and not value.startswith("file://"):
        return None
    value = value[len("file://"):] if value.startswith("file://") else value
    path = Path(value)
    return path if path.is_absolute() else folder / path


def redactor_for(path: Path, text: str | None, message: str = "") -> Redactor:
    """A Redactor of the model file (``text``: its text as parsed), the files it names
    and the files ``message`` names."""
    redactor = Redactor()
    if text is None:
        try:
            text = file_checks.read_text(path)
        except BadInputError:
            text = ""
    redactor.add_text(text)
    redactor.add_referenced(text, path.parent)
    for match in _PATH.finditer(message):
        candidate = re.sub(r":\d+$", "", match.group(0).rstrip(".:"))
        candidate = candidate[5:] if candidate.startswith("file:") else candidate
        redactor.add_file(Path("/" + candidate.lstrip("/")))
    return redactor


def safe(message: str, path: Path, text: str | None = None) -> str:
    """Drake's ``message`` about the model file at ``path`` (``text``: its text as
    parsed, None: read it), reduced to what is safe to print (module docstring)."""
    return redactor_for(path, text, message).message(message)
