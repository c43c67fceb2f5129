"""`drake-aerial plan` of a scenario: the planner's arguments unpacked from the scenario,
the plan as a table (plan.csv) and a figure (plan.png), and its printed summary."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np

from drake_aerial.atomic import atomic_path
from drake_aerial.experiments.sensing_margins import margin_lines
from drake_aerial.model.rotors import FlatPlatformError
from drake_aerial.planning.flat_platform import flat_platform_plan_line
from drake_aerial.planning.branches import reference_branches
from drake_aerial.planning.plan import Plan, base_rates, compute_plan, rotation_steps
from drake_aerial.planning.trajectories import evaluate_flat_output
from drake_aerial.scenario import (
    ResolvedScenario, Scenario, joint_reference_list, resolve)
from drake_aerial.validation import BadInputError


def scenario_branches(resolved: ResolvedScenario):
    """The branches.Branches the resolved scenario's reference starts on: those of its
    initial configuration, moved into its joint limits."""
    def flat_at_start():
        return evaluate_flat_output(resolved.pose_trajectory, resolved.joint_references, 0.0)
    return reference_branches(resolved.parameters, resolved.initial_rotation,
                              resolved.scenario.initial_joints, resolved.joint_limits,
                              flat_at_start)


def plan_arguments(resolved: ResolvedScenario, time_step: float | None = None) -> dict:
    """The keyword arguments of planning.plan.compute_plan (and optimize_plan) that a
    resolved scenario gives: its model (parameters and shipped URL), the branches its
    reference starts on (scenario_branches), its duration and plan_time_step (or
    ``time_step``), and its rotor platform's allocation (scenario_allocator)."""
    scenario = resolved.scenario
    return {"parameters": resolved.parameters, "duration": scenario.duration,
            "time_step": scenario.plan_time_step if time_step is None else time_step,
            "initial_branches": scenario_branches(resolved),
            "model_url": resolved.model.url, "allocator": scenario_allocator(resolved)}


def scenario_allocator(resolved: ResolvedScenario):
    """The allocation of the scenario's rotor platform (None: the ideal wrench)."""
    if resolved.platform is None:
        return None
    from drake_aerial.systems.rotors import make_allocator
    return make_allocator(resolved.platform, resolved.parameters)


def scenario_limits(resolved: ResolvedScenario):
    """The scenario's plan_limits with the derived entries resolved for its model and
    platform (PlanLimits.resolved)."""
    return resolved.scenario.plan_limits.resolved(resolved.parameters,
                                                  thrust_ranges=thrust_ranges(resolved))


def thrust_ranges(resolved: ResolvedScenario):
    """f_max - f_min per rotor of the scenario's platform (N; None: the ideal wrench)."""
    if resolved.platform is None:
        return None
    f_min, f_max = resolved.platform.thrust_bounds()
    return f_max - f_min


def scenario_plan(scenario: Scenario, *, time_step: float | None = None, trajectory=None,
                  joint_references=None) -> Plan:
    """compute_plan of the scenario; ``trajectory`` and ``joint_references`` replace the
    scenario's (drake_aerial.scenario.flat_output); raises SingularConfigurationError at
    a singularity. A flat platform is refused with what the plan asks of it
    (``flat_platform_refusal``)."""
    try:
        resolved = resolve(scenario, trajectory=trajectory, joint_references=joint_references)
    except FlatPlatformError as flat:
        raise flat_platform_refusal(scenario, flat, time_step=time_step, trajectory=trajectory,
                                    joint_references=joint_references) from None
    plan = compute_plan(
        trajectory=resolved.scenario.trajectory if trajectory is None else trajectory,
        joint_references=(joint_reference_list(resolved.scenario, resolved.n)
                          if joint_references is None else joint_references),
        time_step_field="plan_time_step" if time_step is None else "time_step",
        joint_limits=resolved.joint_limits, p_BC=resolved.p_BC,
        **plan_arguments(resolved, time_step))
    plan.limits = scenario_limits(resolved)
    plan.notes = resolved.notes()
    plan.sensing = margin_lines(resolved)
    return plan


def flat_platform_refusal(scenario: Scenario, flat: FlatPlatformError, **plan_arguments
                          ) -> BadInputError:
    """The refusal of a flat platform naming what the scenario's plan asks of it: the
    plan on the ideal wrench (the same scenario without its platform), its largest force
    along z1, when, and the rotor tilt that makes it (planning.flat_platform); the
    platform's own refusal when the plan needs no such force."""
    ideal = copy.deepcopy(scenario)   # a deep copy keeps the fields the YAML gave
    ideal.platform = None
    line = flat_platform_plan_line(scenario_plan(ideal, **plan_arguments), flat.platform,
                                   flat.z1, flat.z1_perp)
    return BadInputError(line or str(flat))


def summary_lines(plan: Plan) -> list[str]:
    """Minimum singularity margins and peak inputs, with the times they occur."""
    t = plan.column("t")
    lines = [f"  {note}" for note in plan.notes]
    for name in ("margin_tilt", "margin_force"):
        i = int(np.argmin(plan.column(name)))
        lines.append(f"  min {name:<13} {plan.column(name)[i]:10.4g}   at t = {t[i]:.3f} s")
    net_force = np.hypot(plan.column("F0_z1"), plan.column("F0_z1perp"))  # |F_d - m g|
    i = int(np.argmin(net_force))
    lines.append(f"  min |F_d - m g|   {net_force[i]:10.4g} N at t = {t[i]:.3f} s")
    lines.extend(limit_lines(plan))
    lines.extend(rotor_lines(plan))
    lines.extend(plan_limit_lines(plan))
    for name in plan.columns:
        if name.startswith(("F0_", "tau0_", "tau_r_")):
            i = int(np.argmax(np.abs(plan.column(name))))
            unit = "N" if name.startswith("F0") else "N m"
            lines.append(f"  peak |{name}| {abs(plan.column(name)[i]):10.4g} {unit:<3}"
                         f" at t = {t[i]:.3f} s")
    return lines + list(plan.sensing)


def limit_lines(plan: Plan) -> list[str]:
    """Per joint with limits: its least margin, or where its reference first leaves the
    limits and by how much at most (rad)."""
    t = plan.column("t")
    lines = []
    for name in plan.columns:
        if not name.startswith("margin_limit_r"):
            continue
        joint, margin = name[len("margin_limit_r"):], plan.column(name)
        i = int(np.argmin(margin))
        outside = np.flatnonzero(margin < 0.0)
        if outside.size:
            lines.append(f"  r_{joint} leaves its limits at t = {t[outside[0]]:.3f} s, by up "
                         f"to {-margin[i]:.4g} rad at t = {t[i]:.3f} s")
        else:
            lines.append(f"  min {name:<13} {margin[i]:10.4g} rad at t = {t[i]:.3f} s")
    return lines


def rotor_lines(plan: Plan) -> list[str]:
    """On a rotor platform: the least margin of the thrusts to their bounds, or where the
    reference's wrench first leaves the envelope, which rotor, and by how much at most
    (N; margin_rotor: the best exact solution's, planning.rotor_envelope), and the
    verdict against the (resolved) plan_limits.min_rotor_margin."""
    if "margin_rotor" not in plan.columns:
        return []
    t, margin = plan.column("t"), plan.column("margin_rotor")
    thrusts = plan.block("thrust_")
    i = int(np.argmin(margin))
    lines = [f"  peak thrust        {thrusts.max():10.4g} N at t = "
             f"{t[int(np.argmax(thrusts.max(axis=1)))]:.3f} s (rotor "
             f"{int(np.argmax(thrusts.max(axis=0))) + 1})"]
    outside = np.flatnonzero(margin < 0.0)
    if outside.size:
        first = outside[0]
        lines.append(f"  the wrench leaves the rotor envelope at t = {t[first]:.3f} s (rotor "
                     f"{_binding_rotor(plan, first)}), by up to {-margin[i]:.4g} N at t = "
                     f"{t[i]:.3f} s (rotor {_binding_rotor(plan, i)}); {outside.size} of "
                     f"{len(t)} samples outside (the thrusts there are the allocation's)")
    else:
        lines.append(f"  min margin_rotor   {margin[i]:10.4g} N at t = {t[i]:.3f} s (rotor "
                     f"{_binding_rotor(plan, i)})")
    bound = None if plan.limits is None else plan.limits.min_rotor_margin
    if bound is not None:       # the headroom plan --optimize keeps for the feedback
        below = np.flatnonzero(margin < bound)
        verdict = ("ok" if not below.size else
                   f"BELOW plan_limits.min_rotor_margin from t = {t[below[0]]:.3f} s "
                   f"({below.size} of {len(t)} samples)")
        lines.append(f"  margin_rotor >= plan_limits.min_rotor_margin = {bound:.4g} N  "
                     f"{verdict}")
    return lines


def _binding_rotor(plan: Plan, row: int) -> int:
    """The (1-based) rotor of the allocation's thrusts nearest its bound at a sample (at
    it, outside the envelope)."""
    f_min, f_max = plan.thrust_bounds
    f = plan.block("thrust_")[row]
    return int(np.argmin(np.minimum(f - f_min, f_max - f))) + 1


def plan_limit_lines(plan: Plan) -> list[str]:
    """Each finite input limit and the base rate of the plan's (resolved) plan_limits:
    its peak against the bound, "ok" or where it is first exceeded (`plan` does not
    refuse these; `plan --optimize` keeps them)."""
    limits = plan.limits
    if limits is None:
        return []
    t = plan.column("t")
    steps = rotation_steps(plan)
    dt = np.diff(t)
    checks = [("|F0|", "N", np.hypot(plan.column("F0_z1"), plan.column("F0_z1perp")),
               limits.max_base_force, "max_base_force"),
              ("|tau0|", "N m", np.linalg.norm(plan.block("tau0_"), axis=1),
               limits.max_base_torque, "max_base_torque"),
              ("|w_WB|", "rad/s", base_rates(plan), limits.max_base_rate, "max_base_rate"),
              ("step/dt", "rad/s", np.concatenate([[0.0], steps / dt]) if dt.size else
               np.zeros(1), limits.max_base_rate, "max_base_rate")]
    for j, bound in enumerate(limits.joint_torque(len(plan.block("tau_r_")[0]))):
        checks.append((f"|tau_r_{j + 1}|", "N m", np.abs(plan.column(f"tau_r_{j + 1}")),
                       bound, "max_joint_torque"))
    lines = []
    for label, unit, values, bound, field in checks:
        if not np.isfinite(bound):
            continue
        i = int(np.argmax(values))
        over = np.flatnonzero(values > bound)
        verdict = ("ok" if not over.size else
                   f"EXCEEDS plan_limits.{field} from t = {t[over[0]]:.3f} s")
        lines.append(f"  peak {label:<13} {values[i]:10.4g} {unit:<5} <= {bound:<8.4g} at "
                     f"t = {t[i]:.3f} s  {verdict}")
    return lines


def write_plan(plan: Plan, out_dir: Path) -> tuple[Path, Path]:
    """Writes plan.csv and plan.png atomically (temporary files, then renamed)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path, png_path = out_dir / "plan.csv", out_dir / "plan.png"
    with atomic_path(csv_path) as tmp:
        np.savetxt(tmp, plan.data, delimiter=",", header=",".join(plan.columns),
                   comments="", fmt="%.17g")
    with atomic_path(png_path) as tmp:
        _plot(plan, tmp)
    return csv_path, png_path


def _plot(plan: Plan, filename: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = plan.column("t")
    panels = [
        ("base origin p_WB (m)", "p_WB_", None),
        ("base attitude q_WB", "q_WB_", None),
        ("joints r (rad)", "r_", None),
        ("base force F0 (N)", "F0_", None),
        ("torques tau0, tau_r (N m)", ("tau0_", "tau_r_"), None),
        ("singularity margins", ("margin_tilt", "margin_force"), "log"),
    ]
    if "margin_rotor" in plan.columns:   # a rotor platform: its thrusts and their margin
        panels += [("rotor thrusts (N; the allocation's)", "thrust_", None),
                   ("margin_rotor (N; < 0: outside the envelope)", "margin_rotor", None)]
    rows = len(panels) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(13, 3 * rows), sharex=True)
    for ax, (title, prefixes, scale) in zip(axes.ravel(), panels):
        prefixes = (prefixes,) if isinstance(prefixes, str) else prefixes
        for i, name in enumerate(plan.columns):
            if name.startswith(prefixes):
                ax.plot(t, plan.data[:, i], label=name)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        # Beside the axes, never over the curves.
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  borderaxespad=0.0)
        if scale:
            ax.set_yscale(scale)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle("drake-aerial plan: reference state and feed-forward input")
    fig.text(0.995, 0.005, "world frame z-up, gravity along -z (the paper's figures are "
             "drawn z-down)", ha="right", va="bottom", fontsize=7, color="0.3")
    fig.tight_layout(rect=(0.0, 0.02, 1.0, 1.0))
    fig.savefig(filename, dpi=110, format="png")
    plt.close(fig)
