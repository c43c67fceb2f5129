"""The summary of a sweep's records: quantiles of every metric, failure and divergence
counts, the worst samples with the command that reruns each, the printed tables, and the
figures (histograms, metrics against the sampled factors, error envelopes over time)."""

from __future__ import annotations

import json
import math
import os
import shlex
import zipfile
from pathlib import Path

import numpy as np

from drake_aerial.atomic import atomic_path
from drake_aerial.simulation.figures import DPI, _pyplot

QUANTILES = {"q05": 5, "q50": 50, "q95": 95}
#: Metrics entries that are settings or lists of events, not per-run numbers.
NOT_METRICS = ("seed", "inertia_factors", "metrics_window_s", "jump_times_s",
               "jump_xi_norms_rad", "unavailable", "diverged")
WORST = 5  # worst samples listed per error metric
RANKED = ("ee_position_error_rms_m", "ee_attitude_error_rms_rad")


def flat_metrics(values: dict | None, prefix: str = "") -> dict:
    """The numeric leaves of a metrics dict by dotted name ('peak_command.tau0_Nm',
    'peak_command.tau_r_Nm[1]'); None stays None."""
    flat = {}
    for key, value in (values or {}).items():
        name = f"{prefix}{key}"
        if not prefix and key in NOT_METRICS:
            continue
        if isinstance(value, dict):
            flat.update(flat_metrics(value, f"{name}."))
        elif isinstance(value, list):
            for i, item in enumerate(value):
                if item is None or (isinstance(item, (int, float))
                                    and not isinstance(item, bool)):
                    flat[f"{name}[{i}]"] = item
        elif value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)):
            flat[name] = value
    return flat


def quantiles(records: list[dict]) -> dict:
    """5/50/95 % quantiles and the max of every metric over the samples that ran to
    their end without diverging ("count": how many had a value)."""
    columns: dict[str, list] = {}
    for record in records:
        if record["status"] == "ok":
            for name, value in flat_metrics(record["metrics"]).items():
                columns.setdefault(name, []).append(value)
    table = {}
    for name, values in columns.items():
        present = np.array([v for v in values if v is not None], dtype=float)
        if present.size == 0:
            table[name] = {**{q: None for q in QUANTILES}, "max": None, "count": 0}
            continue
        table[name] = {**{q: float(np.percentile(present, p)) for q, p in QUANTILES.items()},
                       "max": float(present.max()), "count": int(present.size)}
    return table


def rerun_command(out_dir: Path, name: str) -> str:
    sample_file = Path(out_dir) / "samples" / f"{name}.yaml"
    rerun_out = Path(out_dir) / "rerun" / name
    return shlex.join(["drake-aerial", "simulate", "--scenario_file", str(sample_file),
                       "--scenario_name", name, "--out", str(rerun_out)])


def named_series(out_dir: Path, records: list[dict]) -> dict:
    """{sample name: its series} of the records whose series can be read (_series)."""
    found = {}
    for record in records:
        loaded = _series(Path(out_dir), [record])
        if loaded:
            found[record["name"]] = loaded[0]
    return found


def summarize(records: list[dict], *, out_dir: Path, where: str, wall_time_s: float) -> dict:
    """The summary.json content."""
    by_status = {status: [r["name"] for r in records if r["status"] == status]
                 for status in ("ok", "diverged", "failed")}
    worst = {}
    for key in RANKED:
        ranked = sorted((r for r in records if r["status"] == "ok"
                         and r["metrics"].get(key) is not None),
                        key=lambda r: r["metrics"][key], reverse=True)[:WORST]
        worst[key] = [{"name": r["name"], key: r["metrics"][key],
                       "command": rerun_command(out_dir, r["name"])} for r in ranked]
    from drake_aerial.experiments.sensing_summary import edges, factor_rows
    rows = factor_rows(records, named_series(out_dir, records)) \
        if factor_rows(records) else []
    sensor_factors = {"rows": [{k: v for k, v in row.items() if k not in ("entries", "set")}
                               for row in rows],
                      "edges": edges(records)} if rows else {}
    return {
        **({"sensor_factors": sensor_factors} if sensor_factors else {}),
        "samples": len(records), "ok": len(by_status["ok"]),
        "diverged": len(by_status["diverged"]), "failed": len(by_status["failed"]),
        "diverged_samples": [{"name": name, "command": rerun_command(out_dir, name)}
                             for name in by_status["diverged"]],
        "failed_samples": [{"name": r["name"], "error": r["error"],
                            "command": rerun_command(out_dir, r["name"])}
                           for r in records if r["status"] == "failed"],
        "quantiles": quantiles(records), "worst": worst, "where": where,
        "wall_time_s": wall_time_s,
        "sample_wall_time_s": float(sum(r["wall_time_s"] or 0.0 for r in records)),
    }


def _cell(value, width: int, spec: str, scale=lambda v: v) -> str:
    return f"{'n/a':>{width}}" if value is None else f"{scale(value):{width}{spec}}"


def _cm(metres: float) -> float:
    return 100.0 * metres


def sweep_table(records: list[dict]) -> str:
    """One line per sample."""
    lines = ["  sample        seed  pos RMS (cm)  att RMS (deg)  pos max (cm)  att max (deg)"
             "  jumps  status    peak |tau0| (N m)"]
    for record in records:
        values = record["metrics"] or {}
        peak = (values.get("peak_command") or {}).get("tau0_Nm")
        lines.append(
            f"  {record['name']:<12}  {record['parameters']['random_seed']:>10}  "
            f"{_cell(values.get('ee_position_error_rms_m'), 12, '.3f', _cm)}  "
            f"{_cell(values.get('ee_attitude_error_rms_rad'), 13, '.3f', math.degrees)}  "
            f"{_cell(values.get('ee_position_error_max_m'), 12, '.3f', _cm)}  "
            f"{_cell(values.get('ee_attitude_error_max_rad'), 13, '.3f', math.degrees)}  "
            f"{_cell(values.get('hybrid_jumps'), 5, 'd')}  {record['status']:<8}  "
            f"{_cell(peak, 17, '.3g')}")
    return "\n".join(lines)


#: The quantile rows printed: (metric, label, scale, unit).
PRINTED = (("ee_position_error_rms_m", "EE position RMS", 100.0, "cm"),
           ("ee_attitude_error_rms_rad", "EE attitude RMS", math.degrees(1.0), "deg"),
           ("ee_position_error_max_m", "EE position max", 100.0, "cm"),
           ("ee_attitude_error_max_rad", "EE attitude max", math.degrees(1.0), "deg"),
           ("ee_position_error_final_m", "EE position final", 100.0, "cm"),
           ("ee_attitude_error_final_rad", "EE attitude final", math.degrees(1.0), "deg"),
           ("peak_command.tau0_Nm", "peak |tau0| command", 1.0, "N m"),
           ("hybrid_jumps", "hybrid jumps", 1.0, ""))
#: The quantile rows of a force task's metrics (metrics.json's ``force_task`` entry, over
#: its press window), printed when the records carry them.
FORCE_PRINTED = (("force_task.normal_force_error_rms_n", "force error RMS", 1.0, "N"),
                 ("force_task.normal_force_error_max_n", "force error max", 1.0, "N"),
                 ("force_task.contact_held_fraction", "contact held", 100.0, "%"),
                 ("force_task.tangential_position_error_rms_m", "tangential pos RMS", 100.0,
                  "cm"),
                 ("force_task.tangential_position_error_max_m", "tangential pos max", 100.0,
                  "cm"),
                 ("force_task.attitude_error_rms_rad", "press attitude RMS",
                  math.degrees(1.0), "deg"))


def summary_lines(summary: dict) -> list[str]:
    """The printed summary: quantiles, counts, the worst samples and how to rerun them."""
    lines = [f"  {summary['samples']} samples: {summary['ok']} ok, {summary['diverged']} "
             f"diverged, {summary['failed']} failed ({summary['wall_time_s']:.1f} s on "
             f"{summary['where']})",
             f"  {'':<20}  {'5 %':>9}  {'50 %':>9}  {'95 %':>9}  {'max':>9}"]
    for key, label, scale, unit in PRINTED + FORCE_PRINTED:
        row = summary["quantiles"].get(key)
        if row is None:
            continue
        cells = "  ".join(_cell(row[q], 9, ".3g", lambda v: v * scale)
                          for q in (*QUANTILES, "max"))
        lines.append(f"  {label:<20}  {cells}  {unit}")
    units = {key: (label, scale, unit) for key, label, scale, unit in PRINTED}
    for key in RANKED:
        label, scale, unit = units[key]
        for entry in summary["worst"][key][:1]:
            lines.append(f"  worst {label}: {entry['name']} ({entry[key] * scale:.3g} "
                         f"{unit}); rerun: {entry['command']}")
    for entry in summary["diverged_samples"] + summary["failed_samples"]:
        what = f"failed: {entry['error']}" if "error" in entry else "diverged"
        lines.append(f"  {entry['name']} {what}; rerun: {entry['command']}")
    return lines


def _series(out_dir: Path, records: list[dict]) -> list[dict]:
    """The samples' series files that can be read (a missing or foreign one, e.g. a
    symbolic link planted in the folder, which is not followed, is left out)."""
    loaded = []
    for record in records:
        if record["series"] is None:
            continue
        try:
            fd = os.open(out_dir / record["series"], os.O_RDONLY | os.O_NOFOLLOW)
            with os.fdopen(fd, "rb") as f, np.load(f) as data:
                loaded.append({key: np.asarray(data[key]) for key in data.files})
        except (OSError, ValueError, KeyError, zipfile.BadZipFile, AttributeError):
            continue
    return loaded


def _fig_histograms(records: list[dict]):
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, (key, label, scale, unit) in zip(axes, PRINTED[:2]):
        values = [r["metrics"][key] * scale for r in records
                  if r["status"] == "ok" and r["metrics"].get(key) is not None]
        ax.hist(values, bins=max(5, min(40, len(values) // 4 or 1)), color="tab:blue")
        ax.set_xlabel(f"{label} ({unit})")
        ax.set_ylabel("samples")
    fig.suptitle(f"{len(records)} samples (window metrics; diverged and failed left out)")
    fig.tight_layout()
    return fig


def _fig_factors(records: list[dict], key: str, label: str, scale: float, unit: str):
    from drake_aerial.experiments.sampling import factor_columns
    plt = _pyplot()
    ok = [r for r in records if r["status"] == "ok" and r["metrics"].get(key) is not None]
    columns = factor_columns([r["parameters"] for r in ok])
    count = max(1, len(columns))
    cols = min(5, count)
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False,
                             sharey=True)
    metric = [r["metrics"][key] * scale for r in ok]
    for ax, (name, values) in zip(axes.flat, columns.items()):
        ax.scatter(values, metric, s=8)
        ax.set_xlabel(name, fontsize=8)
        ax.locator_params(nbins=4)
        ax.tick_params(labelsize=7)
    for ax in axes[:, 0]:
        ax.set_ylabel(f"{label} ({unit})", fontsize=8)
    for ax in list(axes.flat)[len(columns):]:
        ax.set_visible(bool(not columns and ax is axes.flat[0]))
    if not columns:
        axes.flat[0].text(0.5, 0.5, "no sampled factor varies", ha="center",
                          transform=axes.flat[0].transAxes)
    fig.suptitle(f"{label} against the sampled factors")
    # (tight_layout of a grid this size costs seconds: fixed margins instead)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.08, top=0.92, wspace=0.15,
                        hspace=0.45)
    return fig


def envelopes(series: list[dict]) -> dict:
    """Median and 5-95 % band over the samples at each logged time (a sample that ended
    early counts until it ended)."""
    length = max(len(s["t"]) for s in series)
    t = next(s["t"] for s in series if len(s["t"]) == length)
    bands = {"t": t}
    for key in ("ee_position_error", "ee_attitude_error"):
        stacked = np.full((len(series), length), np.nan)
        for i, s in enumerate(series):
            stacked[i, :len(s[key])] = s[key]
        bands[key] = np.nanpercentile(stacked, [5, 50, 95], axis=0)
    return bands


def _fig_envelopes(series: list[dict]):
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    if series:
        bands = envelopes(series)
        for ax, (key, label, scale, unit) in zip(axes, [
                ("ee_position_error", "EE position error", 100.0, "cm"),
                ("ee_attitude_error", "EE attitude error", math.degrees(1.0), "deg")]):
            low, median, high = bands[key] * scale
            ax.fill_between(bands["t"], low, high, alpha=0.3, label="5-95 %")
            ax.plot(bands["t"], median, label="median")
            ax.set_ylabel(f"{label} ({unit})")
            ax.legend()
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"EE error envelopes over {len(series)} samples")
    fig.tight_layout()
    return fig


def write_summary(records: list[dict], summary: dict, folder: Path, out_dir: Path
                  ) -> list[Path]:
    """sweep.json (the records in sample order), summary.json and figures/*.png into
    ``folder``; the series are read from the sweep's output folder ``out_dir``."""
    plt = _pyplot()
    paths = []
    for name, content in (("sweep.json", records), ("summary.json", summary)):
        path = folder / name
        with atomic_path(path) as tmp:
            Path(tmp).write_text(json.dumps(content, indent=2, allow_nan=False) + "\n")
        paths.append(path)
    figures = folder / "figures"
    figures.mkdir(exist_ok=True)
    drawn = {"rms_histograms.png": _fig_histograms(records),
             "position_rms_vs_factors.png": _fig_factors(records, *PRINTED[0]),
             "attitude_rms_vs_factors.png": _fig_factors(records, *PRINTED[1]),
             "error_envelopes.png": _fig_envelopes(_series(out_dir, records))}
    from drake_aerial.experiments.sensing_summary import figure as sensor_figure
    sensors = sensor_figure(records)
    if sensors is not None:
        drawn["error_vs_sensor_factors.png"] = sensors
    for name, fig in drawn.items():
        with atomic_path(figures / name) as tmp:
            fig.savefig(tmp, dpi=DPI, format="png")
        plt.close(fig)
        paths.append(figures / name)
    return paths
