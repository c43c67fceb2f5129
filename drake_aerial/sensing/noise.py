"""The sensors' random draws: one numpy Generator per sensor, seeded from the scenario's
seed and the sensor's name, read as a table of rows (row k for sample k), so that a
sample's noise is a function of (seed, name, k) alone: bitwise reproducible, the same in
every context and whatever order the samples are asked for in."""

from __future__ import annotations

import zlib

import numpy as np

#: Separates the sensors' random streams from the disturbance's (1) and the wrist force
#: sensor's (2), drawn from the same seed.
SENSOR_STREAM = 3
#: Rows drawn at a time.
_BLOCK = 4096


def sensor_generator(seed: int, name: str) -> np.random.Generator:
    """The Generator of sensor ``name`` for the scenario's ``seed`` (the name enters
    through its CRC-32: the same on every machine and run, unlike Python's hash)."""
    return np.random.default_rng([int(seed), SENSOR_STREAM, zlib.crc32(name.encode())])


class SampleDraws:
    """Row k of a table of ``normals`` standard normal and ``uniforms`` uniform [0, 1)
    draws per sample, drawn block by block from ``sensor_generator(seed, name)`` as far
    as asked (each block its normals, then its uniforms)."""

    def __init__(self, *, seed: int, name: str, normals: int, uniforms: int = 0):
        self._generator = sensor_generator(seed, name)
        self._normals, self._uniforms = normals, uniforms
        self._blocks: list[np.ndarray] = []

    def row(self, k: int) -> np.ndarray:
        """The draws of sample k >= 0: its normals, then its uniforms."""
        block, index = divmod(int(k), _BLOCK)
        while len(self._blocks) <= block:
            normal = self._generator.standard_normal((_BLOCK, self._normals))
            uniform = self._generator.random((_BLOCK, self._uniforms))
            self._blocks.append(np.hstack([normal, uniform]))
        return self._blocks[block][index]


__all__ = ["SENSOR_STREAM", "sensor_generator", "SampleDraws"]
