"""Robots of a user's own for the defaults' tests: random arms with a light wrist, the
paper's start, and the shape system's mass matrix from MultibodyPlant's kinetic energy."""

import numpy as np

from drake_aerial.math.so3 import lemma1_rate_gradient
from drake_aerial.model.parameters import (
    AerialManipulatorParameters, BaseParameters, LinkParameters)
from drake_aerial.model.plant import StateLayout

#: The paper's start (the Scenario's defaults): base at (1, 0, 0), level, r = (-0.5, 0.5).
PAPER_START = (np.eye(3), np.array([1.0, 0.0, 0.0]), np.array([-0.5, 0.5]))
#: The wrist's mass (kg): the light last link that diverged with the paper's gains.
WRIST_MASS = 0.022


def paper_start_q() -> np.ndarray:
    return StateLayout.make_q(*PAPER_START)


def _rod(mass: float, length: float, radius: float = 0.01) -> list:
    """Principal moments of a solid rod along x (kg m^2)."""
    across = mass * (3.0 * radius * radius + length * length) / 12.0
    return [0.5 * mass * radius * radius, across, across]


def wrist_arm(rng, n: int) -> AerialManipulatorParameters:
    """An n-joint arm with random link masses and lengths, random joint axes (joint 1
    about the paper's z1, so F0 stays in the paper's plane) and a 22 g last link, on a
    base of random mass and inertia."""
    base_mass = float(rng.uniform(1.0, 3.0))
    base_inertia = (base_mass / 1.5 * np.array([0.0294853, 0.0636259, 0.0809362])
                    * rng.uniform(0.7, 1.3, size=3))
    a, b, c = np.sort(base_inertia)
    base_inertia = np.array([a, b, min(c, a + b)])  # keep the triangle inequality
    links = []
    for i in range(n):
        axis = np.array([0.0, -1.0, 0.0]) if i == 0 else rng.normal(size=3)
        mass = WRIST_MASS if i == n - 1 else float(rng.uniform(0.05, 0.25))
        length = float(rng.uniform(0.05, 0.08) if i == n - 1 else rng.uniform(0.1, 0.25))
        links.append(LinkParameters(mass=mass, inertia=_rod(mass, length), length=length,
                                    joint_axis=(axis / np.linalg.norm(axis)).tolist()))
    return AerialManipulatorParameters(
        base=BaseParameters(mass=base_mass, inertia=base_inertia.tolist()),
        links=links).validate()


def kinetic_energy_mass_matrix(plant, q, z1) -> np.ndarray:
    """M_f from the plant's kinetic energy alone: for mu_f = (w0, r1a_dot, r2_dot..) with
    the COM at rest, KE = mu_f^T M_f mu_f / 2 (polarised entry by entry). r1a = r1 + phi
    with phi_dot = a(R0)^T w0 (Lemma 1's tangent map), the base velocity the one that
    holds the COM still."""
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    R0 = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName("base")).rotation().matrix()
    a = lemma1_rate_gradient(R0, z1)
    size = plant.num_velocities() - 3

    def energy(mu_f):
        w0, rdot = mu_f[:3], mu_f[3:].copy()
        rdot[0] -= a @ w0
        v = np.concatenate([R0 @ w0, np.zeros(3), rdot])
        plant.SetVelocities(context, v)
        v[3:6] = -plant.CalcCenterOfMassTranslationalVelocityInWorld(context)
        plant.SetVelocities(context, v)
        return plant.CalcKineticEnergy(context)

    E = np.eye(size)
    M = np.diag([2.0 * energy(E[i]) for i in range(size)])
    for i in range(size):
        for j in range(i + 1, size):
            M[i, j] = M[j, i] = energy(E[i] + E[j]) - 0.5 * (M[i, i] + M[j, j])
    return M
