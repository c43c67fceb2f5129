"""From a finished simulation to the time series (log.npz), the metrics (metrics.json)
and the summary table."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from pydrake.math import RotationMatrix

from drake_aerial.atomic import atomic_path
from drake_aerial.control.layouts import shape_diagnostics_layout
from drake_aerial.control.shape import shape_velocity_map
from drake_aerial.dynamics.decomposition import DynamicsDecomposition
from drake_aerial.math.allocation import EXACT, STATUS_LAYOUT
from drake_aerial.model.layouts import command_layout
from drake_aerial.model.plant import StateLayout, make_plant
from drake_aerial.simulation.force_outputs import (
    force_metrics, force_series, force_summary_rows)
from drake_aerial.simulation.run import SimulationResult
from drake_aerial.simulation.sensing_outputs import (
    ESTIMATION_WINDOW_KEYS, estimation_metrics, estimation_series)
from drake_aerial.validation import plain


def _aligned(logs: dict) -> tuple[np.ndarray, dict]:
    """All loggers publish on one period; trim to the common length."""
    count = min(len(times) for times, _ in logs.values())
    times = next(iter(logs.values()))[0][:count]
    return times, {name: data[:count] for name, (_, data) in logs.items()}


def time_series(result: SimulationResult) -> dict:
    """The log dict of DESIGN/README: true and desired EE pose, base, joints, inputs."""
    closed_loop = result.closed_loop
    n = closed_loop.parameters.n
    plant = closed_loop.plant
    context = plant.CreateDefaultContext()
    t, logs = _aligned(result.logs)
    x = logs["plant_state"]
    layout = StateLayout(n)
    q, v = layout.q(x), layout.v(x)
    names = closed_loop.resolved.names
    frames = ([plant.GetBodyByName(name).body_frame() for name in names.links]
              + [plant.GetFrameByName(names.end_effector_frame)])
    base = plant.GetBodyByName(names.base_body)
    p_WE, R_WE, p_WB, R_WB, points = [], [], [], [], []
    for row in q:
        plant.SetPositions(context, row)
        X_WE = frames[-1].CalcPoseInWorld(context)
        X_WB = base.EvalPoseInWorld(context)
        p_WE.append(X_WE.translation())
        R_WE.append(X_WE.rotation().matrix())
        p_WB.append(X_WB.translation())
        R_WB.append(X_WB.rotation().matrix())
        points.append([f.CalcPoseInWorld(context).translation() for f in frames])
    p_WE, R_WE = np.array(p_WE), np.array(R_WE)
    p_WE_d = logs["p_WE_desired"][:, :3]
    R_WE_d = logs["R_WE_desired"][:, :9].reshape(-1, 3, 3)
    attitude_error = np.array([
        abs(RotationMatrix(Rd.T @ R).ToAngleAxis().angle()) for Rd, R in zip(R_WE_d, R_WE)])
    series = {
        "t": t, "p_WE": p_WE, "R_WE": R_WE, "p_WE_d": p_WE_d, "R_WE_d": R_WE_d,
        "p_WB": np.array(p_WB), "R_WB": np.array(R_WB),
        "q_WB": layout.positions.block(q, "quaternion_WB"),
        "joint_positions": np.array(points), "r": layout.positions.block(q, "r"),
        "rdot": layout.velocities.block(v, "rdot"), "v": v, "command": logs["command"],
        "applied": logs["applied"], "disturbance": logs["disturbance"]}
    if "rotor_thrust_commands" in logs:  # a rotor platform
        series.update(rotor_thrust_commands=logs["rotor_thrust_commands"],
                      rotor_thrusts=logs.get("rotor_thrusts", logs["rotor_thrust_commands"]),
                      allocation_status=logs["allocation_status"],
                      rotor_thrust_bounds=np.vstack(closed_loop.resolved.platform.thrust_bounds()))
    for name in ("contact_force_W", "contact_force_true_W", "tool_tip_W"):  # a tool
        if name in logs:
            series[name] = logs[name]
    if closed_loop.has_shape_law:  # its diagnostics (the quadrotor baseline has none)
        diagnostics = logs["shape_diagnostics"]

        def diagnostic(name):
            return shape_diagnostics_layout(n).block(diagnostics, name)

        series.update({
            "xi_e": diagnostic("xi_e"), "xi_norm": np.linalg.norm(diagnostic("xi_e"), axis=1),
            "branch": diagnostic("branch"), "margin_force": diagnostic("margin_force"),
            "r_f": diagnostic("r_f"), "r_f_d": diagnostic("r_f_d")})
    series.update({
        "ee_position_error": np.linalg.norm(p_WE - p_WE_d, axis=1),
        "ee_attitude_error": attitude_error,
    })
    if getattr(closed_loop, "force_loop", None) is not None:  # a force task
        series.update(force_series(closed_loop.scenario.force_task, logs, series))
    if "state_estimate" in logs:  # flown on the sensors
        series.update(estimation_series(logs, x, n))
    return series


def condition_28(result: SimulationResult, series: dict) -> dict:
    """Theorem 2's gain condition k_mu > lambda_max(M_f_dot) / 2 along the run, with
    M_f = P^T M P of the controller's model and M_f_dot by central differences of the
    logged samples (a diagnostic, not a control input). Its numbers are None (and
    "unavailable" says why) when the run or the window has too few samples."""
    closed_loop = result.closed_loop
    p = closed_loop.controller_parameters
    n = p.n
    k_mu = float(np.diag(closed_loop.scenario.controller.k_mu(n)).min())
    values = {"k_mu_min": k_mu, "half_max_eig_M_f_dot": None,
              "half_max_eig_M_f_dot_window": None, "holds": None, "holds_in_window": None}
    if not closed_loop.has_shape_law:
        values["unavailable"] = "the closed loop's controller is not the shape law (27)"
        return values
    t = series["t"]
    if len(t) < 2:  # a run that diverged within one log period
        values["unavailable"] = f"{len(t)} logged sample(s): too few to differentiate M_f"
        return values
    decomposition = DynamicsDecomposition(make_plant(p), n)
    layout = StateLayout(n)
    M_f = []
    for row in result_states(result):
        d = decomposition.evaluate(layout.q(row), layout.v(row))
        P, _ = shape_velocity_map(d.R_WB, p.z1, n)
        M_f.append(P.T @ d.M @ P)
    M_f_dot = np.gradient(np.array(M_f), t, axis=0)
    half_eig = 0.5 * np.linalg.eigvalsh(0.5 * (M_f_dot + M_f_dot.transpose(0, 2, 1))).max(axis=1)
    half_max = float(half_eig.max())
    values.update(half_max_eig_M_f_dot=half_max, holds=bool(k_mu > half_max))
    window = t >= closed_loop.scenario.metrics_window_start - 1e-12
    if window.any():
        half_max_window = float(half_eig[window].max())
        values.update(half_max_eig_M_f_dot_window=half_max_window,
                      holds_in_window=bool(k_mu > half_max_window))
    else:
        values["unavailable"] = _empty_window(result)
    return values


def _empty_window(result: SimulationResult) -> str:
    start = result.closed_loop.scenario.metrics_window_start
    return f"metrics window [{start:g}, {result.sim_time:g}] s is empty"


def result_states(result: SimulationResult) -> np.ndarray:
    return _aligned(result.logs)[1]["plant_state"]


def metrics(result: SimulationResult, series: dict) -> dict:
    """The metrics.json content (SI units); the window is [metrics_window_start, end].
    A number that cannot be computed is None (JSON null), and "unavailable" maps its key
    to the reason (an empty window; non-finite values of a diverged run)."""
    scenario = result.closed_loop.scenario
    t = series["t"]
    window = t >= scenario.metrics_window_start - 1e-12
    e_p, e_R = series["ee_position_error"], series["ee_attitude_error"]

    def rms(values):
        return float(np.sqrt(np.mean(values[window] ** 2))) if window.any() else None

    def peak(values):
        return float(np.max(values[window])) if window.any() else None

    n = result.closed_loop.parameters.n
    command_layout_n = command_layout(n)

    def command(name):
        return command_layout_n.block(series["command"], name)
    values = {
        "ee_position_error_rms_m": rms(e_p),
        "ee_attitude_error_rms_rad": rms(e_R),
        "ee_position_error_max_m": peak(e_p),
        "ee_attitude_error_max_rad": peak(e_R),
        "ee_position_error_final_m": float(e_p[-1]),
        "ee_attitude_error_final_rad": float(e_R[-1]),
        "metrics_window_s": [float(scenario.metrics_window_start), float(result.sim_time)],
        "hybrid_jumps": len(result.jumps),
        "jump_times_s": [float(time) for time, _ in result.jumps],
        "jump_xi_norms_rad": [float(norm) for _, norm in result.jumps],
        "diverged": bool(result.diverged),
        "seed": int(scenario.random_seed),
        "inertia_factors": [float(f) for f in result.closed_loop.inertia_factors],
        "peak_command": {
            "F0_z1_N": float(np.abs(command("F0_z1")).max()),
            "F0_z1perp_N": float(np.abs(command("F0_z1perp")).max()),
            "tau0_Nm": float(np.linalg.norm(command("tau0"), axis=1).max()),
            "tau_r_Nm": [float(np.abs(tau).max()) for tau in command("tau_r").T],
        },
        "condition_28": condition_28(result, series),
        "sim_time_s": float(result.sim_time),
        "wall_time_s": None if result.wall_time is None else float(result.wall_time),
        "realtime_factor": (None if not result.wall_time
                            else float(result.sim_time / result.wall_time)),
    }
    platform = result.closed_loop.resolved.platform
    if platform is not None:
        values["rotors"] = rotor_report(platform, series, window)
    if scenario.force_task is not None and "normal_force" in series:
        values["force_task"] = force_metrics(scenario.force_task, series)
    sensed = "estimation_nees" in series
    if sensed:  # flown on the sensors
        values.update(estimation_metrics(series, window))
    loaded = result.closed_loop.resolved.model.loaded
    if loaded is not None:
        values["joint_limits"] = joint_limit_report(t, series["r"], loaded.joint_limits)
    keys = WINDOW_KEYS + (ESTIMATION_WINDOW_KEYS if sensed else ())
    unavailable = {} if window.any() else {key: _empty_window(result) for key in keys}
    if "unavailable" in values["condition_28"]:
        unavailable["condition_28"] = values["condition_28"].pop("unavailable")
    values = finite_or_null(values, unavailable)
    values["unavailable"] = unavailable
    values["diverged"] = values["diverged"] or bool(overflowed(unavailable))
    return values


def overflowed(unavailable: dict) -> list:
    """The metrics ``finite_or_null`` found not finite: a number that overflowed is a
    diverged run, even when no state entry did (metrics never say diverged false beside
    a non-finite peak)."""
    return [key for key, reason in unavailable.items() if reason.startswith("not finite")]


#: A thrust command within this fraction of its range from a bound is at the bound.
AT_BOUND_TOLERANCE = 1e-9


def rotor_report(platform, series: dict, window) -> dict:
    """The rotor platform's thrusts and saturation at the logged samples: the peak and
    lowest thrust (N), the fraction of samples with a rotor's allocated thrust at a
    bound and the fraction outside the envelope (the allocation's priority applied),
    the rotor most often at a bound, over the run and over the window."""
    commands, thrusts = series["rotor_thrust_commands"], series["rotor_thrusts"]
    status = STATUS_LAYOUT.block(series["allocation_status"], "status")
    f_min, f_max = platform.thrust_bounds()
    tolerance = AT_BOUND_TOLERANCE * (f_max - f_min)
    at_bound = (commands <= f_min + tolerance) | (commands >= f_max - tolerance)

    def fractions(rows) -> dict:
        if not rows.any():
            return {"at_bound_fraction": None, "outside_envelope_fraction": None,
                    "worst_rotor": None, "worst_rotor_at_bound_fraction": None}
        per_rotor = at_bound[rows].mean(axis=0)
        worst = int(np.argmax(per_rotor))
        return {"at_bound_fraction": float(at_bound[rows].any(axis=1).mean()),
                "outside_envelope_fraction": float((status[rows] != EXACT).mean()),
                "worst_rotor": worst, "worst_rotor_at_bound_fraction": float(per_rotor[worst])}
    return {"count": platform.count, "thrust_min_N": f_min.tolist(),
            "thrust_max_N": f_max.tolist(),
            "peak_thrust_N": float(thrusts.max()), "lowest_thrust_N": float(thrusts.min()),
            "peak_thrust_command_N": float(commands.max()),
            "run": fractions(np.ones(len(status), dtype=bool)), "window": fractions(window)}


def joint_limit_report(t, r, limits) -> list[dict]:
    """Per chain joint of a model file: its limits (rad; None: none) and whether, when
    and by how much the logged joint angle r_i left them (at the logged samples; the
    limits are not enforced). ``limits``: the model's JointLimit entries."""
    t, r = np.asarray(t, float), np.asarray(r, float).reshape(len(t), -1)
    report = []
    for i, limit in enumerate(limits):
        excess = np.maximum(np.maximum(limit.lower - r[:, i], r[:, i] - limit.upper), 0.0)
        outside = np.flatnonzero(excess > 0.0)
        report.append({
            "joint": limit.joint,
            "lower_rad": limit.lower if math.isfinite(limit.lower) else None,
            "upper_rad": limit.upper if math.isfinite(limit.upper) else None,
            "left_limits": bool(outside.size),
            "first_outside_s": float(t[outside[0]]) if outside.size else None,
            "max_excess_rad": float(excess.max()) if len(t) else 0.0,
            "samples_outside": int(outside.size)})
    return report


#: The metrics over the window (None when it holds no sample).
WINDOW_KEYS = ("ee_position_error_rms_m", "ee_attitude_error_rms_rad",
               "ee_position_error_max_m", "ee_attitude_error_max_rad")


def finite_or_null(value, unavailable: dict | None = None, key: str = ""):
    """``value`` with every non-finite float replaced by None (JSON has no NaN or
    infinity), noted in ``unavailable`` (when given) under its top-level key."""
    if isinstance(value, dict):
        return {k: finite_or_null(v, unavailable, key or k) for k, v in value.items()}
    if isinstance(value, list):
        return [finite_or_null(v, unavailable, key) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        if unavailable is not None:
            unavailable.setdefault(key, f"not finite ({value}): the run diverged")
        return None
    return value


def _number(value, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def _cm(metres: float) -> str:
    return f"{100.0 * metres:.4g} cm"


def _degrees(radians: float) -> str:
    return f"{math.degrees(radians):.4g} deg"


def summary_table(values: dict) -> str:
    """The printed summary (EE errors in cm and degrees; metrics.json keeps SI units); a
    missing value reads "n/a: <why>"."""
    unavailable = values.get("unavailable", {})

    def shown(key: str, text) -> str:
        if values[key] is None:
            return f"n/a: {unavailable.get(key, 'not computed')}"
        return text(values[key]) + (f" ({unavailable[key]})" if key in unavailable else "")

    peak = values["peak_command"]

    def bound(value, holds) -> str:
        return "n/a" if value is None else f"{value:.3g} {holds}"
    rows = [
        ("EE position error RMS (window)", shown("ee_position_error_rms_m", _cm)),
        ("EE attitude error RMS (window)", shown("ee_attitude_error_rms_rad", _degrees)),
        ("EE position error max (window)", shown("ee_position_error_max_m", _cm)),
        ("EE attitude error max (window)", shown("ee_attitude_error_max_rad", _degrees)),
        ("EE position error final", shown("ee_position_error_final_m", _cm)),
        ("EE attitude error final", shown("ee_attitude_error_final_rad", _degrees)),
        ("hybrid jumps", f"{values['hybrid_jumps']} at {values['jump_times_s']} s"),
        ("diverged", str(values["diverged"])),
        ("seed", str(values["seed"])),
        ("peak |F0| command", shown("peak_command", lambda v: (
            f"{_number(v['F0_z1_N'], '.3g')}, {_number(v['F0_z1perp_N'], '.3g')} N"))),
        ("peak |tau0| command", f"{_number(peak['tau0_Nm'], '.3g')} N m"),
        ("condition (28)", shown("condition_28", lambda v: (
            f"min k_mu {v['k_mu_min']:.3g} > max lambda(M_f_dot)/2: whole run "
            f"{bound(v['half_max_eig_M_f_dot'], v['holds'])}, window "
            f"{bound(v['half_max_eig_M_f_dot_window'], v['holds_in_window'])}"))),
        ("sim / wall time", f"{values['sim_time_s']:.3g} s / {values['wall_time_s']:.3g} s "
                            f"(x{values['realtime_factor']:.2f})"),
    ]
    if "rotors" in values:
        report = values["rotors"]
        rows.insert(-1, ("rotor thrusts", _rotor_text(report)))
    for row in values.get("joint_limits", []):
        rows.insert(-1, (f"joint {plain(row['joint'], 40)} limits", _joint_limit_text(row)))
    if "force_task" in values:
        for row in force_summary_rows(values["force_task"]):
            rows.insert(-1, row)
    if "nees_mean" in values:  # flown on the sensors
        rows.insert(-1, ("estimation error RMS (window)", (
            shown("estimation_position_error_rms_m", lambda v: f"{1000.0 * v:.3g} mm") + ", "
            + shown("estimation_attitude_error_rms_rad", _degrees) + "; mean NEES "
            + shown("nees_mean", lambda v: f"{v:.3g} (9 if consistent)"))))
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"  {name:<{width}}  {value}" for name, value in rows)


def _rotor_text(report: dict) -> str:
    """The rotor report's summary line."""
    run, window = report["run"], report["window"]

    def share(value) -> str:
        return "n/a" if value is None else f"{100.0 * value:.3g} %"
    return (f"{report['count']} rotors, peak {report['peak_thrust_N']:.3g} N; a rotor at a "
            f"bound {share(run['at_bound_fraction'])} of samples (window "
            f"{share(window['at_bound_fraction'])}), outside the envelope "
            f"{share(run['outside_envelope_fraction'])} (window "
            f"{share(window['outside_envelope_fraction'])}); most often rotor "
            f"{run['worst_rotor']}")


def _joint_limit_text(row: dict) -> str:
    """One joint's line of the joint-limit report."""
    if row["lower_rad"] is None and row["upper_rad"] is None:
        return "none"
    limits = (f"[{_number(row['lower_rad'], '.4g')}, {_number(row['upper_rad'], '.4g')}] "
              "rad")
    if not row["left_limits"]:
        return f"{limits}: kept"
    return (f"{limits}: first outside at {row['first_outside_s']:.4g} s, by up to "
            f"{_number(row['max_excess_rad'], '.3g')} rad (not enforced)")


def write_outputs(series: dict, values: dict, out_dir: Path) -> list[Path]:
    """metrics.json (strict JSON: a NaN raises rather than being written) and log.npz."""
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics_path, log_path = out_dir / "metrics.json", out_dir / "log.npz"
    text = json.dumps(values, indent=2, sort_keys=True, allow_nan=False) + "\n"
    with atomic_path(metrics_path) as tmp:
        Path(tmp).write_text(text)
    with atomic_path(log_path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **series)
    return [metrics_path, log_path]
