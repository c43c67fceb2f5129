"""The packed layouts of the ports that carry derivatives: y1 (the flat output) and y2
(Proposition 1's output). One definition of each, used by the system that writes the
port and by those that read it; the compiled kernels index the same layouts.

A layout is a sequence of blocks; a block is one quantity's derivatives 0..K-1 stacked by
order (K x size, row-major: a rotation's 9 entries row by row). The compiled kernels read
y2 through `y2_blocks` and write it with `pack_y2` (tests/test_layouts.py checks both
against `y2_layout`); after changing a layout, clear numba's caches as `model.layouts` says.
"""

from dataclasses import dataclass

import numpy as np
from numba import njit

from drake_aerial.planning.trajectories import FLAT_ORDER

#: Derivatives 0..FLAT_ORDER of every flat-output quantity (the kernels' ``count``).
DERIVATIVE_COUNT = FLAT_ORDER + 1


@dataclass(frozen=True)
class DerivativeLayout:
    """Named blocks of derivatives 0..count-1, one block after the other."""
    names: tuple
    sizes: tuple
    count: int = DERIVATIVE_COUNT

    @property
    def size(self) -> int:
        return self.count * sum(self.sizes)

    def block_sizes(self) -> list[int]:
        """The length of each block (a Demultiplexer's output sizes)."""
        return [self.count * size for size in self.sizes]

    def column(self, name: str) -> int:
        """Where block ``name`` starts in one derivative's row (the sum of the sizes
        before it)."""
        return sum(self.sizes[: self.names.index(name)])

    def slice(self, name: str) -> slice:
        i = self.names.index(name)
        start = self.count * sum(self.sizes[:i])
        return slice(start, start + self.count * self.sizes[i])

    def block(self, vector, name: str, shape: tuple | None = None) -> np.ndarray:
        """Block ``name`` of a packed vector as (count, size) or (count, *shape)."""
        size = self.sizes[self.names.index(name)]
        return np.asarray(vector)[self.slice(name)].reshape(
            (self.count,) + (tuple(shape) if shape else (size,)))

    def pack(self, *blocks) -> np.ndarray:
        """The packed vector of one (count, ...) array per block, in order."""
        if len(blocks) != len(self.names):
            raise ValueError(f"{len(blocks)} blocks for a layout of {len(self.names)}")
        return np.concatenate([np.asarray(b, float).reshape(self.count, size).ravel()
                               for b, size in zip(blocks, self.sizes)])


def y1_layout(n: int) -> DerivativeLayout:
    """The flat output y1 = (R_WE, p_WE, r2..rn) (FlatOutputTrajectorySource)."""
    return DerivativeLayout(names=("R_WE", "p_WE", "r_rest"), sizes=(9, 3, n - 1))


def y2_layout(n: int) -> DerivativeLayout:
    """Proposition 1's y2 = (p, R0l, r_f = (r1a, r2..rn)) (FlatnessInverse)."""
    return DerivativeLayout(names=("p", "R0l", "r_f"), sizes=(3, 9, n))


_OPTIONS = {"cache": True, "nogil": True}
_Y2 = y2_layout(1)
#: Where p, R0l and r_f start in one derivative's row of y2, and their sizes (r_f, last,
#: has n entries).
Y2_P, Y2_R0L, Y2_R_F = _Y2.column("p"), _Y2.column("R0l"), _Y2.column("r_f")
Y2_P_SIZE, Y2_R0L_SIZE = _Y2.sizes[0], _Y2.sizes[1]
_Y1 = y1_layout(1)
#: Where R_WE, p_WE and r2..rn start in one derivative's row of y1, and the sizes of the
#: first two.
Y1_R_WE, Y1_P_WE, Y1_R_REST = _Y1.column("R_WE"), _Y1.column("p_WE"), _Y1.column("r_rest")
Y1_R_WE_SIZE, Y1_P_WE_SIZE = _Y1.sizes[0], _Y1.sizes[1]


@njit(**_OPTIONS)
def _derivative_block(vector, count, column, size):
    return vector[count * column: count * (column + size)].reshape(count, size)


@njit(**_OPTIONS)
def y2_blocks(y2, n):
    """The blocks of a packed y2 of an n-joint arm as derivative arrays (views of y2:
    read them, copy before writing): p (count, 3), R0l (count, 9) and r_f (count, n)."""
    y2 = np.ascontiguousarray(y2)   # (the array itself when it is, as a port's)
    count = y2.shape[0] // (Y2_R_F + n)
    return (_derivative_block(y2, count, Y2_P, Y2_P_SIZE),
            _derivative_block(y2, count, Y2_R0L, Y2_R0L_SIZE),
            _derivative_block(y2, count, Y2_R_F, n))


@njit(**_OPTIONS)
def y1_blocks(y1, n):
    """The blocks of a packed y1 of an n-joint arm as derivative arrays (views): R_WE
    (count, 3, 3), p_WE (count, 3) and r2..rn (count, n - 1), as `y1_layout`'s block."""
    y1 = np.ascontiguousarray(y1)   # (the array itself when it is, as a port's)
    count = y1.shape[0] // (Y1_R_WE_SIZE + Y1_P_WE_SIZE + n - 1)
    p_start = count * Y1_P_WE
    r_start = count * Y1_R_REST
    return (y1[:p_start].reshape(count, 3, 3), y1[p_start:r_start].reshape(count, 3),
            y1[r_start:].reshape(count, n - 1))


@njit(**_OPTIONS)
def pack_y2(p, R0l, r_f):
    """The packed y2 of the derivative arrays p (count, 3), R0l (count, 9), r_f (count, n)."""
    count, n = r_f.shape
    y2 = np.zeros(count * (Y2_R_F + n))
    y2[count * Y2_P: count * (Y2_P + Y2_P_SIZE)] = p.ravel()
    y2[count * Y2_R0L: count * (Y2_R0L + Y2_R0L_SIZE)] = R0l.ravel()
    y2[count * Y2_R_F:] = r_f.ravel()
    return y2


__all__ = ["DERIVATIVE_COUNT", "DerivativeLayout", "y1_layout", "y2_layout", "y1_blocks",
           "y2_blocks", "pack_y2", "Y2_P", "Y2_R0L", "Y2_R_F"]
