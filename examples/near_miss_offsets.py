"""Tracking against joint 1's offset from the base COM (the near-miss class).

The plant is a model file whose base COM sits a distance d from joint 1's axis; the
controller runs on the nearest model of the paper's class, its base COM moved onto the
axis (docs/design.md, "The near-miss class"). This script writes variants of
drake_aerial/models/paper_arm.urdf with the base link's COM moved by d along the base's
+z (above joint 1's axis, as on an airframe whose arm hangs below it), then runs, for
each d and seed,

- `paper`: the paper's law with its integrals, under the paper's perturbations
  (disturbance, model error, actuator lag and delay);
- `paper_compensated`: the same with the Remark 8 observers (time constant 0.05 s),
  integrals off;
- `slow_observers`: `paper_compensated` with the observers' time constant at 0.3 s;

and, as the `hold` part, a constant end-effector pose (no disturbance, no model error;
lag and delay on; the paper's start, joints at 0) with the observers on, at one offset
along the base's z and along its x, for each observer time constant.

It writes into --out the variant files, results.json (one record per run, with the
`drake-aerial simulate` line that repeats it on the variant file written there),
table.md (a row per offset, every law, with the command of this script that repeats
the row) and near_miss_offsets.png (EE position and attitude RMS against d, each law).
Runs are sequential; a 10 s run takes a few seconds once the kernels are compiled.

    .venv/bin/python examples/near_miss_offsets.py --out near_miss --seeds 0 1 2    # everything
    .venv/bin/python examples/near_miss_offsets.py --out nm --offsets 0 4 --seeds 0 1 \
        --parts tracking
    .venv/bin/python examples/near_miss_offsets.py --out nm --parts hold --hold_time_constants 0.1
"""

import argparse
import dataclasses
import json
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

import drake_aerial
from drake_aerial import load_scenario, metrics, simulate, time_series
from drake_aerial.scenario import resolve

SOURCE = Path(drake_aerial.__file__).resolve().parent / "models" / "paper_arm.urdf"
AXES = {"z": (0.0, 0.0, 1.0), "x": (1.0, 0.0, 0.0)}
#: The laws flown: name -> (shipped scenario, overrides).
LAWS = {"paper": ("paper", ""), "paper_compensated": ("paper_compensated", ""),
        "slow_observers": ("paper_compensated", "compensation: {time_constant: 0.3}")}
#: The hold's acceptance bound on both EE errors (m and rad).
SETTLED = 1e-3
#: The hold: the paper's start, joints at 0, a constant pose in reach (check it holds
#: with d = 0: the class model itself).
HOLD_TEXT = ("disturbance: {enabled: false}, uncertainty: {enabled: false}, "
             "trajectory: !WaypointTrajectory {times: [0.0, 10.0], "
             "positions: [[1.2, 0.0, 0.0], [1.2, 0.0, 0.0]], "
             "rpy: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}, initial_joints: [0.0, 0.0]")


def write_variant(folder: Path, offset_m: float, axis: str) -> Path:
    """paper_arm.urdf with the base link's inertial origin at offset_m along the base's
    `axis` (joint 1's axis is the base's y through its origin, so the offset is the
    distance from the axis)."""
    tree = ET.parse(SOURCE)
    (origin,) = [link.find("inertial/origin") for link in tree.getroot().iter("link")
                 if link.get("name") == "base"]
    origin.set("xyz", " ".join(repr(offset_m * c) for c in AXES[axis]))
    path = (folder / f"paper_arm_{axis}{100 * offset_m:g}cm.urdf").resolve()
    tree.write(path, xml_declaration=True, encoding="unicode")
    return path


def _model_file(path: Path) -> str:
    return f"model_file: {{file: {path}, base_body: base, end_effector_frame: end_effector}}"


def run_one(law: str, text: str, duration: float) -> dict:
    """Simulates the shipped scenario `law` with the overrides `text`; the metrics and
    the resolved model's offset and moment."""
    scenario = load_scenario(scenario_name=law, scenario_text="{" + text + "}")
    window_start = min(scenario.metrics_window_start, duration / 2)
    scenario = dataclasses.replace(scenario, duration=duration,
                                   metrics_window_start=window_start)
    loaded = resolve(scenario).model.loaded
    start = time.perf_counter()
    result = simulate(scenario)
    series = time_series(result)
    values = metrics(result, series)
    keys = ("ee_position_error_rms_m", "ee_attitude_error_rms_rad",
            "ee_position_error_final_m", "ee_attitude_error_final_rad", "diverged")
    record = {key: values[key] for key in keys}
    record.update(joint1_offset_m=loaded.joint1_offset, gravity_moment_Nm=loaded.gravity_moment,
                  window_s=list(values["metrics_window_s"]), duration_s=duration,
                  wall_s=time.perf_counter() - start, command=(
                      f"drake-aerial simulate --scenario_name {law} --scenario_text "
                      f"\"{{{text}, duration: {duration:g}, "
                      f"metrics_window_start: {window_start:g}}}\""))
    record["settled_s"] = settling_time(series)
    if "wrench_estimate" in result.logs:  # the observers' estimate
        estimate = np.asarray(result.logs["wrench_estimate"][1])
        record["estimate_final"] = estimate[-1].tolist()
        # The share of samples with a component of f_hat at its bound (force_limit).
        at_bound = np.abs(estimate[:, :3]) >= scenario.compensation.force_limit * (1 - 1e-12)
        record["force_estimate_at_bound"] = float(np.mean(np.any(at_bound, axis=1)))
    return record


def settling_time(series: dict, bound: float = SETTLED) -> float:
    """The first logged time after which both EE errors stay within `bound` (m, rad);
    inf if they end outside it."""
    outside = np.flatnonzero((series["ee_position_error"] > bound)
                             | (series["ee_attitude_error"] > bound))
    t = series["t"]
    if len(outside) == 0:
        return float(t[0])
    return float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else float("inf")


def tracking(args, folder: Path, report) -> None:
    for d_cm in args.offsets:
        path = write_variant(folder, d_cm / 100, "z")
        for seed in args.seeds:
            for law in args.laws:
                name, overrides = LAWS[law]
                text = ", ".join(x for x in (_model_file(path), f"random_seed: {seed}",
                                             overrides) if x)
                record = run_one(name, text, args.duration)
                report(dict(part="tracking", law=law, axis="z", offset_cm=d_cm, seed=seed,
                            **record))


def hold(args, folder: Path, report) -> None:
    for axis in args.hold_axes:
        path = write_variant(folder, args.hold_offset / 100, axis)
        for T in args.hold_time_constants:
            text = (f"{_model_file(path)}, {HOLD_TEXT}, "
                    f"compensation: {{time_constant: {T!r}}}")
            record = run_one("paper_compensated", text, args.hold_duration)
            report(dict(part="hold", law="paper_compensated", axis=axis,
                        offset_cm=args.hold_offset, time_constant_s=T, **record))


def _number(value, scale: float = 1.0) -> float:
    """A metric as a float (a diverged run's missing value: nan)."""
    return float("nan") if value is None else scale * float(value)


def _spread(values, digits: str = ".2f") -> str:
    """mean (min-max) of the finite values."""
    values = np.asarray([v for v in values if np.isfinite(v)])
    if len(values) == 0:
        return "-"
    if len(values) == 1:
        return format(values[0], digits)
    return (f"{format(values.mean(), digits)} ({format(values.min(), digits)}–"
            f"{format(values.max(), digits)})")


def _script(*args) -> str:
    return ".venv/bin/python examples/near_miss_offsets.py --out near_miss " + " ".join(
        str(a) for a in args)


def table(records: list, seeds) -> str:
    """The tracking table (a row per offset: each law's mean (min-max) over the seeds)
    and the hold table, each row with the command that repeats it."""
    tracked = [r for r in records if r["part"] == "tracking"]
    laws = [law for law in LAWS if any(r["law"] == law for r in tracked)]
    lines = []
    if tracked:
        seed_text = " ".join(str(s) for s in seeds)
        lines += ["| d (cm, base +z) | m_b g d (N m) | " + " | ".join(
                      f"`{law}` EE pos RMS (cm) | `{law}` EE att RMS (°)" for law in laws)
                  + " | diverged | command |",
                  "|---" * (4 + 2 * len(laws)) + "|"]
        for d in sorted({r["offset_cm"] for r in tracked}):
            rows = [r for r in tracked if r["offset_cm"] == d]
            cells = []
            for law in laws:
                mine = [r for r in rows if r["law"] == law]
                cells += [_spread([_number(r["ee_position_error_rms_m"], 100) for r in mine]),
                          _spread([_number(r["ee_attitude_error_rms_rad"], 180 / np.pi)
                                   for r in mine])]
            diverged = sum(bool(r["diverged"]) for r in rows)
            lines.append(f"| {d:g} | {rows[0]['gravity_moment_Nm']:.3f} | " + " | ".join(cells)
                         + f" | {diverged} of {len(rows)} | `"
                         + _script("--parts tracking --offsets", f"{d:g}", "--seeds", seed_text,
                                   "--laws", *laws)
                         + "` |")
    held = [r for r in records if r["part"] == "hold"]
    if held:
        lines += ["", "| hold: base COM offset | observer T (s) | EE pos error at end (m) | "
                      "EE att error at end (rad) | end (s) | within 1e-3 from (s) | "
                      "f̂ at its bound (samples) | command |",
                  "|---|---|---|---|---|---|---|---|"]
        lines += [f"| {r['offset_cm']:g} cm along base {r['axis']} | {r['time_constant_s']:g} | "
                  f"{_number(r['ee_position_error_final_m']):.2g} | "
                  f"{_number(r['ee_attitude_error_final_rad']):.2g} | {r['duration_s']:g} | "
                  f"{r['settled_s']:.2f} | {100 * r['force_estimate_at_bound']:.1f} % | `"
                  + _script("--parts hold --hold_axes", r["axis"], "--hold_offset",
                            f"{r['offset_cm']:g}", "--hold_time_constants",
                            f"{r['time_constant_s']:g}")
                  + "` |" for r in held]
    return "\n".join(lines) + "\n"


def figure(records: list, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
    for ax, key, scale, label in (
            (axes[0], "ee_position_error_rms_m", 100, "EE position RMS (cm)"),
            (axes[1], "ee_attitude_error_rms_rad", 180 / np.pi, "EE attitude RMS (°)")):
        for law, marker in zip(LAWS, "os^"):
            rows = [r for r in records if r["part"] == "tracking" and r["law"] == law]
            if not rows:
                continue
            d = np.array([r["offset_cm"] for r in rows])
            y = np.array([_number(r[key], scale) for r in rows])
            (points,) = ax.plot(d, y, marker, label=f"{law} (each seed)", alpha=0.7)
            offsets = np.unique(d)
            ax.plot(offsets, [np.nanmean(y[d == o]) for o in offsets], "-",
                    color=points.get_color())
        ax.set_xlabel("base COM above joint 1's axis, d (cm)")
        ax.set_ylabel(label)
        ax.set_yscale("log")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="folder for the outputs")
    parser.add_argument("--offsets", type=float, nargs="+", default=[0, 2, 4, 6, 8, 10],
                        metavar="CM", help="base COM offsets above joint 1's axis (cm)")
    parser.add_argument("--duration", type=float, default=10.0, metavar="S",
                        help="length of the tracking runs (default 10 s; the metrics "
                             "window is [3 s, end], or the second half of a shorter run)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--laws", nargs="+", choices=list(LAWS), default=list(LAWS),
                        help="the laws of the tracking runs (module docstring)")
    parser.add_argument("--parts", nargs="+", choices=("tracking", "hold"),
                        default=["tracking", "hold"])
    parser.add_argument("--hold_offset", type=float, default=5.0, metavar="CM")
    parser.add_argument("--hold_axes", nargs="+", choices=sorted(AXES), default=["z", "x"],
                        help="the base axes the hold's base COM is moved along")
    parser.add_argument("--hold_duration", type=float, default=10.0, metavar="S")
    parser.add_argument("--hold_time_constants", type=float, nargs="+",
                        default=[0.05, 0.2, 0.3], metavar="S",
                        help="observer time constants of the hold runs")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    records = []

    def report(record: dict) -> None:
        records.append(record)
        print(json.dumps({k: v for k, v in record.items() if k != "command"}), flush=True)
        (args.out / "results.json").write_text(json.dumps(records, indent=1))

    for part in args.parts:
        {"tracking": tracking, "hold": hold}[part](args, args.out, report)
    (args.out / "table.md").write_text(table(records, args.seeds))
    if any(r["part"] == "tracking" for r in records):
        figure(records, args.out / "near_miss_offsets.png")
    print(table(records, args.seeds))


if __name__ == "__main__":
    main()
