"""Shared test fixtures: models, random states and polynomial jets."""

import dataclasses
import enum
import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce

from drake_aerial.control.config import ControllerConfig
from drake_aerial.math.jet import Jet
from drake_aerial.math.so3 import exp_so3
from drake_aerial.math.jet import hat
from drake_aerial.model.parameters import (
    AerialManipulatorParameters, LinkParameters, paper_parameters, three_joint_parameters)

MODELS = {"paper": paper_parameters, "three_joint": three_joint_parameters}


def random_rotation(rng) -> np.ndarray:
    return exp_so3(rng.uniform(-np.pi, np.pi) * _unit(rng.normal(size=3)))


def _unit(v):
    return v / np.linalg.norm(v)


def random_rotation_jet(rng, order=2):
    """R exp(hat(w(t))) with w(0) = 0, a valid rotation jet (series of the exponential)."""
    w = Jet.from_derivatives(np.vstack([np.zeros(3), rng.normal(size=(order, 3))]))
    E = term = Jet.constant(np.eye(3), order)
    for k in range(1, order + 1):
        term = term @ hat(w) / k
        E = E + term
    return random_rotation(rng) @ E


def random_arm(rng, n: int) -> AerialManipulatorParameters:
    """An n-joint arm on the paper's base with random link masses, lengths and joint axes
    (joint 1 about the paper's z1)."""
    links = []
    for i in range(n):
        axis = [0.0, -1.0, 0.0] if i == 0 else _unit(rng.normal(size=3)).tolist()
        links.append(LinkParameters(mass=float(rng.uniform(0.05, 0.3)),
                                    inertia=[2e-5, 2.2e-4, 2.2e-4],
                                    length=float(rng.uniform(0.1, 0.3)), joint_axis=axis))
    return AerialManipulatorParameters(base=paper_parameters().base, links=links).validate()


def random_general_arm(rng, n: int) -> AerialManipulatorParameters:
    """An n-joint arm of general geometry on the paper's base, with products of inertia:
    random joint offsets and 3-D COMs (link frames), full link inertias (a box turned by
    a random rotation), random joint axes (joint 1 about the paper's z1) and a random
    end-effector attitude."""
    base = paper_parameters().base
    base.inertia_products = [0.002, -0.001, 0.0015]
    links = []
    for i in range(n):
        axis = [0.0, -1.0, 0.0] if i == 0 else _unit(rng.normal(size=3)).tolist()
        mass = float(rng.uniform(0.05, 0.3))
        a, b, c = rng.uniform(0.03, 0.1, size=3)
        R = random_rotation(rng)
        inertia = R @ np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) @ R.T * mass / 12
        links.append(LinkParameters(
            mass=mass, inertia=np.diag(inertia).tolist(), length=0.2, joint_axis=axis,
            joint_offset=rng.uniform(-0.2, 0.2, size=3).tolist(),
            com=rng.uniform(-0.1, 0.1, size=3).tolist(),
            inertia_products=[float(inertia[0, 1]), float(inertia[0, 2]),
                              float(inertia[1, 2])]))
    return AerialManipulatorParameters(
        base=base, links=links,
        end_effector_rpy=rng.uniform(-np.pi, np.pi, size=3).tolist()).validate()


ARMS = {"generated": random_arm, "general": random_general_arm}
#: The shipped models and a three-joint arm of general geometry.
GEOMETRY_MODELS = {**MODELS,
                   "general": lambda: random_general_arm(np.random.default_rng(7), 3)}


def plant_acceleration(plant, context, R_WB, F0_B, tau0, tau_r):
    """MultibodyPlant's own forward dynamics under base force/torque (base frame, at the
    base origin) and joint torques: the generalized acceleration output."""
    applied = ExternallyAppliedSpatialForce()
    applied.body_index = plant.GetBodyByName("base").index()
    applied.p_BoBq_B = np.zeros(3)
    applied.F_Bq_W = SpatialForce(R_WB @ tau0, R_WB @ F0_B)
    plant.get_applied_spatial_force_input_port().FixValue(
        context, AbstractValue.Make([applied]))
    plant.get_actuation_input_port().FixValue(context, tau_r)
    return plant.get_generalized_acceleration_output_port().Eval(context)


def poly_jet(coefficients, t0, order):
    """Jet at t0 of the array polynomial sum_j coefficients[j] t^j (exact Taylor shift)."""
    coefficients = np.asarray(coefficients, dtype=float)
    c = np.zeros((order + 1,) + coefficients.shape[1:])
    for j, a in enumerate(coefficients):
        for k in range(min(j, order) + 1):
            c[k] += math.comb(j, k) * t0 ** (j - k) * a
    return Jet(c)


def poly_value(coefficients, t):
    return sum(a * t**j for j, a in enumerate(np.asarray(coefficients, dtype=float)))


def assert_bad_input(capsys, main, argv, message, out) -> None:
    """The CLI ``main(argv)`` exits 2 with one line on stderr holding ``message``, no
    traceback, and writes nothing at ``out``."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert message in lines[0] and "Traceback" not in captured.err, lines[0]
    assert not out.exists()


# ----- configs with every field drawn ---------------------------------------------------
#: Where a field's default gives no scale to draw around: a default of 0 ("off") is
#: drawn in [0, bound] (or left off), a default of inf ("no cap") in [low, high] (or
#: left infinite). A field not named here is drawn by the generic rule (`random_config`).
ZERO_DEFAULT_BOUNDS = {"ki": 20.0, "ki_r": 2.0, "lag_compensation_lead": 0.05}
INFINITE_DEFAULT_RANGES = {"acceleration_limit": (2.0, 20.0),
                           "desired_rate_limit": (0.2, 2.0),
                           "desired_acceleration_limit": (0.5, 5.0)}


def random_config(rng, cls, n: int, **fixed):
    """An instance of the config dataclass ``cls`` for an n-joint arm with EVERY field
    drawn at random (a field added later is drawn too), except those in ``fixed``:

    - a positive default d: uniform in [0.2 d, 2 d], per entry of a list;
    - a default of 0 (off): off one time in three, else uniform in [0, bound]
      (ZERO_DEFAULT_BOUNDS, 1 for a field not there), per entry; a null default (off)
      likewise, null where 0 would be drawn;
    - a default of inf (no cap): infinite one time in two, else uniform in its range
      (INFINITE_DEFAULT_RANGES, [1, 10] for a field not there);
    - a bool: either;
    - a choice (an enum member): any of its members.

    A list of 3 (per world axis) stays 3 long; a list of 1 (one value for every joint
    channel) becomes n long. Not validated (the caller's system validates it)."""
    values = {}
    for field in dataclasses.fields(cls):
        if field.name in fixed:
            values[field.name] = fixed[field.name]
            continue
        default = (field.default if field.default is not dataclasses.MISSING
                   else field.default_factory())
        values[field.name] = _draw(rng, field.name, default, n)
    return cls(**values)


def _draw(rng, name, default, n):
    if isinstance(default, enum.Enum):
        members = list(type(default))
        return members[int(rng.integers(len(members)))]
    if default is None:  # a null default (off): as a default of 0, null for 0
        drawn = _draw(rng, name, 0.0, n)
        return None if drawn == 0.0 else drawn
    if isinstance(default, bool):
        return bool(rng.integers(2))
    if isinstance(default, list):
        size = 3 if len(default) == 3 else n
        entries = np.broadcast_to(np.asarray(default, float), (size,))
    else:
        entries = np.asarray([float(default)])
    first = float(entries[0])
    if first == 0.0:
        drawn = (np.zeros(entries.size) if rng.uniform() < 1 / 3
                 else rng.uniform(0.0, ZERO_DEFAULT_BOUNDS.get(name, 1.0), entries.size))
    elif math.isinf(first):
        low, high = INFINITE_DEFAULT_RANGES.get(name, (1.0, 10.0))
        drawn = (np.full(entries.size, math.inf) if rng.uniform() < 0.5
                 else rng.uniform(low, high, entries.size))
    else:
        drawn = entries * rng.uniform(0.2, 2.0, entries.size)
    return drawn.tolist() if isinstance(default, list) else float(drawn[0])



#: A gain given as its default in a model-file scenario's YAML: the package's own
#: defaults (gains, trajectory, start) rather than the robot's (the user guide's "A
#: robot's own defaults"), for tests that fly the paper's model from a file.
PACKAGE_GAINS = (f"controller: {{kp: {dataclasses.asdict(ControllerConfig())['kp']}}}")
