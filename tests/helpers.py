"""Shared test fixtures: models and random states."""

import numpy as np

from drake_aerial.math.so3 import exp_so3
from drake_aerial.model.parameters import paper_parameters, three_joint_parameters

MODELS = {"paper": paper_parameters, "three_joint": three_joint_parameters}


def random_rotation(rng) -> np.ndarray:
    return exp_so3(rng.uniform(-np.pi, np.pi) * _unit(rng.normal(size=3)))


def _unit(v):
    return v / np.linalg.norm(v)
