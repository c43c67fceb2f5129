"""Drake's parse of a model file, its errors and warnings as one BadInputError line
(reduced to what is safe to print, ``model.redaction``; a failed internal condition of
Drake, which pydrake raises as SystemExit, included), and the first parse that finds the
joints off the arm (``model.prepare`` welds them).
"""

from __future__ import annotations

import contextlib
import logging
import re
from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_aerial.model import packages, redaction
from drake_aerial.model.file_checks import LOOP
from drake_aerial.model.native_stderr import held_back
from drake_aerial.validation import (
    BadInputError, drake_condition, drake_failure, one_line, shown)

#: Words of Drake's parse warnings that mean the model read is not the file's (Drake
#: replaces a non-physical inertia, for one, and warns): these are errors here.
FATAL_WARNINGS = ("inertia", "mass")
#: How Drake names a text parsed from a string in its messages.
_STRING_SOURCE = re.compile(r"<literal-string>\.(urdf|sdf)")


def kind_of(path: Path) -> str:
    """Drake's file type of the text: a xacro file expands to URDF."""
    return "sdf" if path.suffix.lower() == ".sdf" else "urdf"


def _clean(message: str, path: Path) -> str:
    """One line; a prepared text's source named as the file."""
    return _STRING_SOURCE.sub(f"{path} (as prepared)", " ".join(message.split()))


def drake_message(message: str, path: Path, text: str | None) -> str:
    """Drake's message about the file as one safe line, naming the file."""
    message = redaction.safe(_clean(message, path), path, text)
    return message if str(path) in message else f"model file {path.name}: {message}"


@contextlib.contextmanager
def errors_of(path: Path, text: str | None = None):
    """Drake's parse and finalize errors as one BadInputError line (``text``: the text
    parsed, None: the file's)."""
    try:
        yield
    except BadInputError:
        raise
    except UnicodeDecodeError:  # a name of an included file, read by pybind11
        raise BadInputError(f"model file {path.name}: a name in a file it includes is not "
                            "UTF-8 text; model files are read as UTF-8") from None
    except SystemExit as error:
        failure = drake_failure(error)
        if failure is None:
            raise
        raise BadInputError(f"model file {path.name}: Drake refused the model: "
                            f"{drake_condition(failure)}") from None
    except Exception as error:  # noqa: BLE001 - Drake's parser raises many types
        raise BadInputError(drake_message(one_line(error), path, text)) from None


@contextlib.contextmanager
def prefixed(path: Path):
    """Our own checks' errors, prefixed with the file's name (a name Drake read from an
    included file that is not UTF-8 is one too)."""
    try:
        yield
    except BadInputError as error:
        raise BadInputError(f"model file {path.name}: {error}") from None
    except UnicodeDecodeError:  # a name of an included file, read by pybind11
        raise BadInputError(f"model file {path.name}: a name in a file it includes is not "
                            "UTF-8 text; model files are read as UTF-8") from None


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record):
        self.records.append(record)


def _element_at(path: Path, text: str | None, message: str) -> str:
    """'link 'NAME': ' of the link (or joint) at the line a Drake message points to."""
    found = re.search(f"(?:{re.escape(str(path))}|{_STRING_SOURCE.pattern}):(\\d+):", message)
    if not found:
        return ""
    source = path.read_text(errors="replace") if text is None else text
    lines = source.splitlines()[:int(found.groups()[-1])]
    names = re.findall(r"<(link|joint)\s+name\s*=\s*[\"']([^\"']+)", "\n".join(lines))
    return f"{names[-1][0]} {shown(names[-1][1])}: " if names else ""


@contextlib.contextmanager
def parse_warnings(path: Path, text: str | None, *, keep: list | None):
    """Drake's parse warnings, held back: one that changes the model read
    (FATAL_WARNINGS) is a BadInputError; the others, reduced to safe lines, are appended
    to ``keep`` (once, when the file is checked: the caller logs them when the file is
    taken), else dropped (the other parses)."""
    logger = logging.getLogger("drake")
    handler, propagate = _Collect(), logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate
    for record in handler.records:
        message = record.getMessage()
        if any(word in message.lower() for word in FATAL_WARNINGS):
            line = drake_message(message, path, text)
            raise BadInputError(f"{_element_at(path, text, message)}{line}")
    if keep is not None:
        keep.extend(drake_message(record.getMessage(), path, text)
                    for record in handler.records)


def add_models(plant: MultibodyPlant, path: Path, text: str | None, package_paths=(), *,
               warnings: list | None = None) -> list:
    """Parses the file at ``path`` (``text``: its prepared text instead) into the plant;
    returns the model instances. ``warnings``: a list for Drake's parse warnings."""
    parser = Parser(plant)
    packages.populate(parser.package_map(), path, package_paths)
    with parse_warnings(path, text, keep=warnings), errors_of(path, text), \
            held_back(f"model file {path.name}"):
        if text is None:
            return parser.AddModels(file_name=str(path))
        return parser.AddModelsFromString(text, kind_of(path))


def tree_of(plant: MultibodyPlant, instance) -> dict:
    """{child body index: the joint that moves it}, or a BadInputError naming the
    kinematic loop: a body that two joints move, or joints that lead back to a body."""
    inboard = {}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        child = joint.child_body().index()
        if child in inboard:
            raise BadInputError(
                f"a kinematic loop: body {shown(joint.child_body().name())} is the child of "
                f"two joints, {shown(inboard[child].name())} and {shown(joint.name())}; "
                f"{LOOP}")
        inboard[child] = joint
    for start in inboard:
        body, seen = start, []
        while body in inboard:
            if body in seen:
                names = ", ".join(shown(inboard[b].name()) for b in seen[seen.index(body):])
                raise BadInputError(
                    f"a kinematic loop: the joints {names} lead from body "
                    f"{shown(plant.get_body(body).name())} back to it; {LOOP}")
            seen.append(body)
            body = inboard[body].parent_body().index()
    return inboard


def joints_off_the_arm(path: Path, text: str | None, package_paths, base_body: str,
                       end_effector_frame: str) -> tuple[str, ...]:
    """The movable joints below the base and off its path to the end-effector frame, from
    a parse without geometry; none when the file is not one model with that base and
    frame below it (the full parse then names what is wrong)."""
    plant = MultibodyPlant(0.0)
    instances = add_models(plant, path, text, package_paths)
    if len(instances) != 1:
        return ()
    (instance,) = instances
    if not (plant.HasBodyNamed(base_body, instance)
            and plant.HasFrameNamed(end_effector_frame, instance)):
        return ()
    base = plant.GetBodyByName(base_body, instance).index()
    with prefixed(path):
        inboard = tree_of(plant, instance)

    def up_to_base(body) -> list:
        """The bodies from ``body`` up to the base (excluded); None if not below it."""
        bodies = []
        while body != base:
            if body not in inboard:
                return None
            bodies.append(body)
            body = inboard[body].parent_body().index()
        return bodies

    on_path = up_to_base(plant.GetFrameByName(end_effector_frame, instance).body().index())
    if on_path is None:
        return ()
    off = []
    for child, joint in inboard.items():
        if (child not in on_path and joint.type_name() != "weld"
                and up_to_base(child) is not None):
            off.append(joint.name())
    return tuple(sorted(off))
