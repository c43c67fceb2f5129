"""Checks shared by the typed configurations: one-line BadInputErrors that name the field.

``check_fields`` walks a dataclass tree against its type hints before any field-specific
check runs, so that a NaN is reported as a NaN in the field that holds it, a string where
a number belongs as such, a finite number beyond bounds.MAX_MAGNITUDE (1e9) as out of
bounds, a list longer than its bound (bounds.LIST_BOUNDS) before any entry of it is looked
at, and numpy scalars and arrays are accepted (converted in place to the Python
floats, ints and lists the YAML schema declares).
"""

import dataclasses
import enum
import math
import numbers
import re
import types
import typing

import numpy as np

from drake_aerial import bounds
from drake_aerial.bounds import MAX_MAGNITUDE

#: Seeds are unsigned 32-bit integers, as Drake's RandomGenerator takes them.
MAX_SEED = 2**32 - 1


class BadInputError(ValueError):
    """The user's input is unusable: a one-line message that names the field (or flag, or
    file) and why. The command line reports it as bad input (exit 2); any other exception
    is a bug of the package."""


def one_line(error: BaseException) -> str:
    """An exception's message on one line (its type's name when it has none)."""
    return " ".join(str(error).split()) or type(error).__name__


class Choice(str, enum.Enum):
    """A string choice of a configuration (YAML reads and writes its value): compares
    equal to its value, and prints as it."""

    def __str__(self) -> str:
        return self.value

    __format__ = str.__format__

    @classmethod
    def read(cls, name: str, value) -> "Choice":
        """``value`` (a member, or its string) as a member; a BadInputError naming the
        field ``name`` and the choices otherwise."""
        try:
            return cls(value)
        except ValueError:
            raise BadInputError(f"{name}={str(value)!r} must be one of "
                                f"{', '.join(member.value for member in cls)}") from None


#: The longest name read from a file that a message quotes (characters, escaped); a
#: longer one is cut, its end shown as "...".
MAX_SHOWN_NAME = 80


def shown(name, limit: int = MAX_SHOWN_NAME) -> str:
    """A name read from a file as a message quotes it: Python's repr (every control or
    non-printable character escaped, so it cannot start a line of its own), cut to about
    ``limit`` characters."""
    text = repr(str(name))
    return text if len(text) <= limit else f"{text[:limit - 4]}...{text[-1]}"


def plain(name, limit: int = MAX_SHOWN_NAME) -> str:
    """A name read from a file as a list or a note prints it, unquoted: every control or
    non-printable character escaped, cut to about ``limit`` characters."""
    text = escaped(name)
    return text if len(text) <= limit else f"{text[:limit - 3]}..."


def escaped(text: str) -> str:
    """``text`` with every control or non-printable character escaped as repr does (a
    message line that holds no line break, carriage return or terminal escape)."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text))


def drake_failure(error: BaseException) -> str | None:
    """The message of a failed internal condition of Drake, else None: pydrake raises it
    as SystemExit ("Failure at <file>:<line> in <function>(): condition '...' failed."),
    which is no exit of the caller; raised inside a simulation (from a system's Python
    callback, through Drake's C++) it comes back as a RuntimeError of the same text."""
    if isinstance(error, SystemExit):
        text = error.code if isinstance(error.code, str) else ""
    elif isinstance(error, RuntimeError):
        text = str(error)
    else:
        return None
    return " ".join(text.split()) if _DRAKE_FAILURE.match(text) else None


#: Drake's message of a failed DRAKE_DEMAND (drake/common/drake_assert_and_throw.cc).
_DRAKE_FAILURE = re.compile(r"Failure at \S+:\d+ in .*\(\): condition '.*' failed")


def drake_condition(message: str) -> str:
    """The function and condition of Drake's failure message, without Drake's source
    path: "Joint(): condition '...' failed"."""
    _, _, rest = message.partition(" in ")
    return rest.rstrip(".") or message


def check_positive(name: str, value) -> None:
    """A finite number > 0 (bools are not numbers here)."""
    if not (_is_real(value) and math.isfinite(value) and value > 0):
        raise BadInputError(f"{name}={value!r} must be positive and finite")


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def count_bound(owner: type, field: str) -> tuple[str, int] | None:
    """(name, value) of the bound of drake_aerial.bounds on the list field ``field`` of
    the dataclass ``owner`` (or of a class it derives from), else None."""
    for cls in getattr(owner, "__mro__", ()):
        found = bounds.list_bound(cls.__name__, field)
        if found is not None:
            return found
    return None


def check_count(owner: type, field: str, value, name: str) -> None:
    """A list field within its bound (bounds.LIST_BOUNDS), checked before any entry."""
    found = count_bound(owner, field)
    if found is not None and isinstance(value, (list, tuple, np.ndarray)) and \
            len(value) > found[1]:
        raise BadInputError(f"{name} has {len(value)} entries, more than {found[1]} "
                            f"(drake_aerial.bounds.{found[0]})")


def check_fields(obj, path: str = "", *, infinite_ok: frozenset = frozenset()):
    """Type, NaN and infinity checks of every field of the dataclass ``obj`` (recursive).

    ``infinite_ok`` holds the dotted paths of the fields where +inf means "off"."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        name = f"{path}{f.name}"
        check_count(type(obj), f.name, getattr(obj, f.name), name)
        value = _checked(getattr(obj, f.name), hints[f.name], name, infinite_ok)
        setattr(obj, f.name, value)
    return obj


def _checked(value, hint, name: str, infinite_ok):
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        for option in options:
            if isinstance(option, type) and dataclasses.is_dataclass(option) \
                    and isinstance(value, option):
                return check_fields(value, f"{name}.", infinite_ok=infinite_ok)
        if isinstance(value, str) and str in options:  # e.g. a shipped model's name
            return value
        plain = [o for o in options if o is not type(None)]
        if len(plain) == 1 and not dataclasses.is_dataclass(plain[0]):   # Optional[x]
            return _checked(value, plain[0], name, infinite_ok)
        names = ", ".join(getattr(o, "__name__", str(o)) for o in options)
        raise BadInputError(f"{name} must be one of {names}, got {type(value).__name__}")
    if origin is list:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            raise BadInputError(f"{name}={value!r} must be a list")
        (item,) = typing.get_args(hint)
        return [_checked(v, item, f"{name}[{i}]", infinite_ok) for i, v in enumerate(value)]
    if hint is float:
        if not _is_real(value):
            raise BadInputError(f"{name}={value!r} must be a number")
        value = float(value)
        if math.isnan(value):
            raise BadInputError(f"{name} is NaN")
        if math.isinf(value) and not (value > 0 and _root(name) in infinite_ok):
            raise BadInputError(f"{name}={value!r} must be finite")
        if math.isfinite(value) and abs(value) > MAX_MAGNITUDE:
            raise BadInputError(f"{name}={value!r} is beyond the bound {MAX_MAGNITUDE:g} of "
                                "every number of a configuration (products of such values "
                                "overflow)")
        return value
    if hint is int:
        if not (isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))):
            raise BadInputError(f"{name}={value!r} must be an integer")
        return int(value)
    if hint is bool:
        if not isinstance(value, (bool, np.bool_)):
            raise BadInputError(f"{name}={value!r} must be true or false")
        return bool(value)
    if hint is str:
        if not isinstance(value, str):
            raise BadInputError(f"{name}={value!r} must be a string")
        return value
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if not isinstance(value, hint):
            raise BadInputError(f"{name} must be a {hint.__name__}, got {type(value).__name__}")
        return check_fields(value, f"{name}.", infinite_ok=infinite_ok)
    return value  # other (Drake) types are checked by their owners


def _root(name: str) -> str:
    """'a.b[2]' -> 'a.b' (an infinite entry of a list is judged by the list's name)."""
    return name.split("[")[0]
