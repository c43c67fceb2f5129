"""Named blocks of a packed float64 vector: where each quantity sits, declared once.

A `Layout` lists its blocks in order, each with a shape (a scalar is ``()``); it gives
their offsets, slices and views, packs them, and is what every port, state group and
constant array of the package is declared with (the ``layouts`` module of each folder).
Compiled kernels read the same offsets as module constants, taken from the layout.
"""

from __future__ import annotations

import dataclasses
import math
from collections import namedtuple
from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Layout:
    """Blocks ``(name, shape)`` one after the other, each stored row-major."""
    blocks: tuple

    @staticmethod
    def of(*blocks) -> "Layout":
        """A layout of ``(name, size)`` or ``(name, shape)`` pairs, in order."""
        normalised = []
        for name, shape in blocks:
            shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
            normalised.append((name, tuple(int(s) for s in shape)))
        names = [name for name, _ in normalised]
        if len(set(names)) != len(names):
            raise ValueError(f"repeated block names in {names}")
        return Layout(tuple(normalised))

    @cached_property
    def names(self) -> tuple:
        return tuple(name for name, _ in self.blocks)

    @property
    def sizes(self) -> list[int]:
        """The length of each block, in order (a Demultiplexer's output sizes)."""
        return list(self._sizes)

    @cached_property
    def size(self) -> int:
        return sum(self._sizes)

    def shape(self, name: str) -> tuple:
        return self.blocks[self._index(name)][1]

    def offset(self, name: str) -> int:
        return self._slices[self._index(name)].start

    def slice(self, name: str) -> slice:
        return self._slices[self._index(name)]

    def block(self, vector, name: str) -> np.ndarray:
        """Block ``name`` of a packed vector (or of each row of a stack of them, the last
        axis packed), in its shape."""
        vector = np.asarray(vector)
        if vector.shape[-1] != self.size:
            raise ValueError(f"a vector of {vector.shape[-1]} entries for a layout of "
                             f"{self.size}")
        index = self._index(name)
        return vector[..., self._slices[index]].reshape(vector.shape[:-1]
                                                        + self.blocks[index][1])

    def pack(self, **values) -> np.ndarray:
        """The packed vector of one value per block (each reshaped to its block)."""
        if values.keys() != self._indices.keys():
            raise ValueError(f"blocks {sorted(values)} for a layout of {list(self.names)}")
        packed = np.empty(self.size)
        for (name, _), part in zip(self.blocks, self._slices):
            value = values[name]
            if isinstance(value, (float, int)):    # (a scalar: no array to build)
                size = 1
            else:
                value = np.asarray(value, dtype=float).reshape(-1)
                size = value.size
            if size != part.stop - part.start:
                raise ValueError(f"block {name!r} takes {part.stop - part.start} entries, "
                                 f"got {size}")
            packed[part] = value
        return packed

    def pack_from(self, source, **values) -> np.ndarray:
        """``pack`` with every block named as a field of the dataclass ``source`` (a
        config) read from that field, and the others from ``values``: a gain is then
        packed where the config declares it, by its name, with no argument list to keep
        in step. A block given both ways is refused (one source per block)."""
        fields = {field.name for field in dataclasses.fields(source)} & set(self.names)
        twice = fields & values.keys()
        if twice:
            raise ValueError(f"blocks {sorted(twice)} given by {type(source).__name__} "
                             "and by name")
        return self.pack(**values, **{name: getattr(source, name) for name in fields})

    def offsets(self, until: str | None = None):
        """The blocks' offsets as a named tuple (``offsets().kp``), for the compiled
        kernels to read as a module constant (numba freezes a global tuple); only up to
        block ``until`` when given, for a layout whose later blocks move with the arm's
        size."""
        names = self.names if until is None else self.names[: self._index(until) + 1]
        return namedtuple("Offsets", names)(*(self.offset(name) for name in names))

    # Computed once per layout (the layouts of the hot paths are built once and cached).
    @cached_property
    def _sizes(self) -> tuple:
        return tuple(math.prod(shape) for _, shape in self.blocks)

    @cached_property
    def _slices(self) -> tuple:
        starts = np.concatenate([[0], np.cumsum(self._sizes, dtype=int)]).tolist()
        return tuple(slice(start, stop) for start, stop in zip(starts[:-1], starts[1:]))

    @cached_property
    def _indices(self) -> dict:
        return {name: i for i, name in enumerate(self.names)}

    def _index(self, name: str) -> int:
        try:
            return self._indices[name]
        except KeyError:
            raise KeyError(f"no block {name!r} in {list(self.names)}") from None


__all__ = ["Layout"]
