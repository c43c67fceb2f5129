"""The divergence check's per-tick test compiled (numba): whether a plant state is within
the bounds of simulation.divergence (its definitions)."""

from numba import njit

#: Where the base origin p_WB sits in x = (q, v) (model.plant.StateLayout).
_POSITION_START, _POSITION_END = 4, 7


@njit(cache=True, nogil=True)
def state_within_bounds(x, p_reference, position_bound, state_bound):
    """Whether every entry of the plant state x is within its bound: |p_WB - p_reference|
    (per axis) within ``position_bound``, every other |entry| within ``state_bound``. A
    NaN is not within any bound; no square is taken (which would overflow on a huge
    entry)."""
    for i in range(x.shape[0]):
        if _POSITION_START <= i < _POSITION_END:
            if not abs(x[i] - p_reference[i - _POSITION_START]) <= position_bound:
                return False
        elif not abs(x[i]) <= state_bound:
            return False
    return True
