"""Drake's parse of a model file, its errors and warnings as one BadInputError line, and
the first parse that finds the joints off the arm (``model.prepare`` welds them).
"""

from __future__ import annotations

import contextlib
import logging
import re
from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_aerial.model import packages
from drake_aerial.validation import BadInputError, one_line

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


@contextlib.contextmanager
def errors_of(path: Path):
    """Drake's parse and finalize errors as one BadInputError line."""
    try:
        yield
    except BadInputError:
        raise
    except Exception as error:  # noqa: BLE001 - Drake's parser raises many types
        message = _clean(one_line(error), path)
        if str(path) not in message:
            message = f"model file {path.name}: {message}"
        raise BadInputError(message) from None


@contextlib.contextmanager
def prefixed(path: Path):
    """Our own checks' errors, prefixed with the file's name."""
    try:
        yield
    except BadInputError as error:
        raise BadInputError(f"model file {path.name}: {error}") from None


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
    return f"{names[-1][0]} {names[-1][1]!r}: " if names else ""


@contextlib.contextmanager
def parse_warnings(path: Path, text: str | None, *, show: bool):
    """Drake's parse warnings, held back: one that changes the model read
    (FATAL_WARNINGS) is a BadInputError; the others are logged after the parse when
    ``show`` (once, when the file is checked), else dropped (the other parses)."""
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
            line = _clean(message, path)
            if str(path) not in line:
                line = f"model file {path.name}: {line}"
            raise BadInputError(f"{_element_at(path, text, message)}{line}")
    if show:
        for record in handler.records:
            logger.handle(record)


def add_models(plant: MultibodyPlant, path: Path, text: str | None, package_paths=(), *,
               show_warnings: bool = False) -> list:
    """Parses the file at ``path`` (``text``: its prepared text instead) into the plant;
    returns the model instances."""
    parser = Parser(plant)
    packages.populate(parser.package_map(), path, package_paths)
    with parse_warnings(path, text, show=show_warnings), errors_of(path):
        if text is None:
            return parser.AddModels(file_name=str(path))
        return parser.AddModelsFromString(text, kind_of(path))


def _inboard(plant: MultibodyPlant, instance) -> dict:
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    return {joint.child_body().index(): joint for joint in joints}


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
    inboard = _inboard(plant, instance)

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
