"""The reference state and feed-forward input along a whole trajectory (what
`drake-aerial plan` writes as plan.csv and plan.png: drake_aerial.experiments.plan_outputs)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drake_aerial.bounds import MAX_PLAN_SAMPLES
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.math.so3 import SingularConfigurationError
from drake_aerial.model.parameters import AerialManipulatorParameters
from drake_aerial.model.plant import make_plant
from drake_aerial.planning.branches import Branches, limit_bounds, limit_margin
from drake_aerial.planning.drake_trajectories import checked_flat_output
from drake_aerial.planning.feedforward import feedforward_input
from drake_aerial.planning.flatness import flatness_inverse
from drake_aerial.planning.rotor_envelope import RotorEnvelope, rotor_columns
from drake_aerial.planning.trajectories import evaluate_flat_output
from drake_aerial.validation import BadInputError


def plan_columns(n: int, limited=(), rotors: int = 0) -> list[str]:
    """The plan's columns; ``limited``: the (1-based) joints with finite limits, each with
    a column margin_limit_rJ; ``rotors``: on a rotor platform, its rotor count: columns
    thrust_1..thrust_N, rotor_outside and margin_rotor (rotor_envelope) at the end."""
    joints = range(1, n + 1)
    return (["t", "p_WB_x", "p_WB_y", "p_WB_z", "q_WB_w", "q_WB_x", "q_WB_y", "q_WB_z"]
            + [f"r_{i}" for i in joints]
            + ["w_WB_B_x", "w_WB_B_y", "w_WB_B_z", "v_WB_W_x", "v_WB_W_y", "v_WB_W_z"]
            + [f"rdot_{i}" for i in joints]
            + ["F0_z1", "F0_z1perp", "tau0_x", "tau0_y", "tau0_z"]
            + [f"tau_r_{i}" for i in joints]
            + ["margin_tilt", "margin_force"]
            + [f"margin_limit_r{j}" for j in limited]
            + (rotor_columns(rotors) if rotors else []))


@dataclass
class Plan:
    columns: list[str]
    data: np.ndarray  # one row per sample
    #: The (resolved) PlanLimits the plan's summary judges it by (None: none).
    limits: object = None
    #: (f_min, f_max) of a rotor platform's thrusts (None: the ideal wrench).
    thrust_bounds: object = None
    #: One line per change made to the user's model (a model file's lumped bodies, its
    #: base frame, ...), printed before the plan's summary.
    notes: list = field(default_factory=list)
    #: What the sensors cost the law's channels (experiments.sensing_margins), printed
    #: after the plan's summary; empty without sensors.
    sensing: list = field(default_factory=list)

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def block(self, prefix: str) -> np.ndarray:
        return self.data[:, [i for i, c in enumerate(self.columns) if c.startswith(prefix)]]


def sample_times(duration: float, time_step: float, name: str = "time_step") -> np.ndarray:
    """0, h, 2 h, ... up to ``duration``: at most bounds.MAX_PLAN_SAMPLES of them."""
    if not (math.isfinite(time_step) and time_step > 0):
        raise BadInputError(f"{name}={time_step!r} must be positive")
    if duration / time_step > MAX_PLAN_SAMPLES:
        raise BadInputError(f"{name}={time_step!r} gives {duration / time_step:.3g} plan "
                            f"samples over duration={duration!r} s, more than "
                            f"{MAX_PLAN_SAMPLES}")
    count = int(math.floor(duration / time_step + 1e-9))
    return time_step * np.arange(count + 1)


def compute_plan(parameters: AerialManipulatorParameters, trajectory, joint_references, *,
                 duration: float, time_step: float, initial_branches: tuple[float, float],
                 model_url: str | None = None, time_step_field: str = "time_step",
                 joint_limits=(), allocator=None, p_BC=None) -> Plan:
    """The reference at every sample of [0, duration], ``time_step`` apart (at most
    bounds.MAX_PLAN_SAMPLES; a BadInputError names ``time_step_field``); raises
    SingularConfigurationError at a singularity.

    ``trajectory``: the end-effector pose (a PoseTrajectory or a Drake PiecewisePose);
    ``joint_references``: the n - 1 references of joints 2..n (checked over the run,
    drake_trajectories.checked_flat_output). ``initial_branches``: the (r1a, phi) to start
    on (flatness.initial_branches of the initial configuration), or a
    `branches.Branches` (joint limits considered: branches.reference_branches);
    ``model_url``: the shipped model's package URL the plant is parsed from (None:
    generated from ``parameters``); ``joint_limits``: (lower, upper) per joint (rad, or
    JointLimit entries), a column margin_limit_rJ for each joint with finite ones (the
    distance to the nearer limit, negative outside); ``allocator``: a rotor platform's
    allocation (math.allocation.Allocator; None: the ideal wrench), the thrusts of the
    feed-forward (F0, tau0) and their margin as columns (rotor_envelope). ``p_BC``: the
    controller's base frame C in a model file's base frame B (model.base_frame), whose
    origin and velocity the rows then give (None: C is B)."""
    n = parameters.n
    bounds = [limit_bounds(limit) for limit in joint_limits]
    limited = [j for j, (lo, hi) in enumerate(bounds) if math.isfinite(lo) or
               math.isfinite(hi)]
    times = sample_times(duration, time_step, time_step_field)
    sampler = ReferenceSampler(parameters, initial_branches, model_url=model_url)
    envelope = None if allocator is None else RotorEnvelope(allocator)
    branches = sampler.initial_branches
    rows, previous_quaternion, previous_net_force = [], None, None
    pose_trajectory, references = checked_flat_output(trajectory, joint_references, n - 1,
                                                      duration)
    for t in times:
        flat = evaluate_flat_output(pose_trajectory, references, t)
        reference, F0, tau0, tau_r = sampler.sample(flat, branches)
        branches = (float(reference.r1a.value), float(reference.phi.value))
        net_force = reference.R_WB @ reference.F0_B  # = F_d - m g
        if previous_net_force is not None and float(net_force @ previous_net_force) < 0:
            raise SingularConfigurationError(
                f"the net force F_d - m g passes through zero between t={times[len(rows) - 1]:.6g}"
                f" and t={t:.6g} s (it reverses): the base attitude would flip by 180 deg")
        previous_net_force = net_force
        quaternion = _quaternion_wxyz(reference.R_WB, previous_quaternion)
        previous_quaternion = quaternion
        p_WB, v_WB_W = reference.p_WB, reference.v_WB_W
        if p_BC is not None:  # the rows give B's origin and velocity, the state's
            p_W = reference.R_WB @ np.asarray(p_BC, float)
            p_WB, v_WB_W = p_WB - p_W, v_WB_W - np.cross(reference.R_WB @ reference.w_WB_B,
                                                         p_W)
        rows.append(np.concatenate([
            [t], p_WB, quaternion, reference.r, reference.w_WB_B,
            v_WB_W, reference.rdot, F0, tau0, tau_r,
            [reference.margin_tilt, reference.margin_force],
            [limit_margin(reference.r[j], *bounds[j]) for j in limited],
            [] if envelope is None else envelope.rotor_columns(np.concatenate([F0, tau0]))]))
    return Plan(columns=plan_columns(n, [j + 1 for j in limited],
                                     0 if envelope is None else envelope.count),
                data=np.array(rows),
                thrust_bounds=None if envelope is None else (envelope.f_min, envelope.f_max))


class ReferenceSampler:
    """The reference and its feed-forward input at one sample of a flat output: what
    compute_plan does per row, for callers that sample on their own (the optimizer).
    Arguments as compute_plan's."""

    def __init__(self, parameters: AerialManipulatorParameters,
                 initial_branches: tuple[float, float], *, model_url: str | None = None):
        self.parameters = parameters
        plant = make_plant(self.parameters, url=model_url)
        self.decomposition = DynamicsDecomposition(plant, self.parameters.n)
        branches = Branches(*initial_branches)
        #: (r1a, phi) of the initial configuration: the branches to start on.
        self.initial_branches = (branches.r1a, branches.phi)
        #: The multiples of 2 pi added to r2..rn (joint limits; empty: none).
        self.rest_offsets = tuple(branches.rest_offsets)

    def sample(self, flat, branches: tuple[float, float]):
        """(reference, F0, tau0, tau_r) of the FlatOutput ``flat``, on the branches
        (r1a, phi) nearest ``branches``; raises SingularConfigurationError."""
        reference = flatness_inverse(self.parameters, flat, r1a_branch=branches[0],
                                     phi_branch=branches[1], rest_offsets=self.rest_offsets)
        F0, tau0, tau_r = feedforward_input(self.decomposition, reference)
        return reference, F0, tau0, tau_r


def _quaternion_wxyz(R, previous) -> np.ndarray:
    """The unit quaternion of R, signed to be continuous with the previous sample."""
    from pydrake.math import RotationMatrix
    q = RotationMatrix(R).ToQuaternion().wxyz()
    if previous is not None and float(q @ previous) < 0:
        q = -q
    return q


def rotation_steps(plan: Plan) -> np.ndarray:
    """The base's rotation angle (rad) from each sample to the next (its quaternions;
    one fewer than the samples)."""
    q = plan.block("q_WB_")
    # Unit quaternions an angle a apart on the sphere are 2 sin(a / 2) apart, and the
    # rotation between them is 2 a (well conditioned at small angles, unlike acos).
    chord = np.minimum(np.linalg.norm(q[1:] - q[:-1], axis=1),
                       np.linalg.norm(q[1:] + q[:-1], axis=1))
    return 4.0 * np.arcsin(np.clip(0.5 * chord, 0.0, 1.0))


def base_rates(plan: Plan) -> np.ndarray:
    """|w_WB| of each sample (rad/s)."""
    return np.linalg.norm(plan.block("w_WB_B_"), axis=1)
