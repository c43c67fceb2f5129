"""The summary of a sweep over sensor factors (Sweep.sensors): one row per sample with
the factor it sets and its value, and a figure of the tracking error against each
factor with the edge of stability (the first value of the factor's list at which the
loop diverged) marked.

A row also gives the EE attitude error's largest spectral line over the metrics window
and the error's RMS within 30 % of it (from the sample's series): a loop that has lost
a channel's stability oscillates at that channel's frequency (which ``plan`` prints the
margins of), bounded by the nonlinearities, before it diverges. The series' log period
bounds what is seen (lines up to half its rate)."""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.simulation.figures import _pyplot


def _entries(record: dict) -> dict:
    return (record.get("parameters") or {}).get("sensor_entries") or {}


def _number(value) -> str:
    return f"{value:g}"


#: The band about the largest line in which the oscillation's RMS is taken (x its Hz).
BAND = (0.7, 1.3)


def spectral_line(series: dict, window) -> tuple:
    """(Hz, rad): the largest line of the EE attitude error's spectrum over the window
    [start, end] (its mean removed) and the error's RMS in BAND about it; (None, None)
    for fewer than 8 samples."""
    t = np.asarray(series["t"], dtype=float)
    error = np.asarray(series["ee_attitude_error"], dtype=float)
    inside = (t >= window[0]) & (t <= window[1])
    if inside.sum() < 8:
        return None, None
    x = error[inside] - error[inside].mean()
    f = np.fft.rfftfreq(x.size, float(np.median(np.diff(t[inside]))))
    power = np.abs(np.fft.rfft(x)) ** 2
    line = float(f[1 + int(np.argmax(power[1:]))])
    band = (f >= BAND[0] * line) & (f <= BAND[1] * line)
    return line, math.sqrt(2.0 * float(power[band].sum())) / x.size


def factor_rows(records: list[dict], series: dict | None = None) -> list[dict]:
    """Per sample that sets sensor factors: the factor(s) ("a, b" for a product point,
    the gains the sample sets first), the value(s), the metrics, whether it diverged
    (and when) and, with its series ({name: series}), the attitude error's largest line
    (spectral_line)."""
    rows = []
    for record in records:
        if not _entries(record):
            continue
        gains = (record.get("parameters") or {}).get("gains") or {}
        entries = {**gains, **_entries(record)}
        values = record.get("metrics") or {}
        rows.append({
            "name": record["name"], "factor": ", ".join(entries),
            "value": ", ".join(_number(v) for v in entries.values()),
            "entries": entries, "status": record["status"],
            "set": (record.get("parameters") or {}).get("sensors") or {},
            "position_rms_m": values.get("ee_position_error_rms_m"),
            "attitude_rms_rad": values.get("ee_attitude_error_rms_rad"),
            "estimation_position_rms_m": values.get("estimation_position_error_rms_m"),
            "estimation_attitude_rms_rad": values.get("estimation_attitude_error_rms_rad"),
            "nees_mean": values.get("nees_mean"),
            "stopped_at_s": values.get("sim_time_s") if record["status"] == "diverged"
            else None})
        mine = (series or {}).get(record["name"])
        line = (spectral_line(mine, values["metrics_window_s"])
                if mine is not None and values.get("metrics_window_s") else (None, None))
        rows[-1].update(line_hz=line[0], line_rms_rad=line[1])
    return rows


def _cell(value, spec: str, scale: float = 1.0) -> str:
    return "n/a" if value is None else f"{value * scale:{spec}}"


def factor_table(records: list[dict], series: dict | None = None) -> list[str]:
    """The rows as a Markdown table (none without sensor factors)."""
    rows = factor_rows(records, series)
    if not rows:
        return []
    lines = ["| factor | value | EE RMS (cm) | EE attitude RMS (deg) | estimation position "
             "RMS (mm) | estimation attitude RMS (deg) | nees_mean | attitude line (Hz) | "
             "its RMS (deg) | diverged |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        diverged = ("no" if row["status"] == "ok" else "failed" if row["status"] == "failed"
                    else "yes" if row["stopped_at_s"] is None
                    else f"at {row['stopped_at_s']:.2f} s")
        lines.append(
            f"| {row['factor']} | {row['value']} | "
            f"{_cell(row['position_rms_m'], '.3f', 100.0)} | "
            f"{_cell(row['attitude_rms_rad'], '.3f', math.degrees(1.0))} | "
            f"{_cell(row['estimation_position_rms_m'], '.3f', 1e3)} | "
            f"{_cell(row['estimation_attitude_rms_rad'], '.4f', math.degrees(1.0))} | "
            f"{_cell(row['nees_mean'], '.2f')} | {_cell(row['line_hz'], '.1f')} | "
            f"{_cell(row['line_rms_rad'], '.3f', math.degrees(1.0))} | {diverged} |")
    return lines


def factor_groups(records: list[dict]) -> dict:
    """{label: (factor, rows)}: the samples along one factor, the others fixed (a factor
    set alone, or a product point whose other factors keep one value), in the sweep's
    order; the label names the factor and the fixed ones."""
    grouped = {}
    for row in factor_rows(records):
        grouped.setdefault(tuple(row["entries"]), []).append(row)
    found = {}
    for names, rows in grouped.items():
        varying = [n for n in names if len({r["entries"][n] for r in rows}) > 1]
        if len(varying) > 1:
            continue
        factor = varying[0] if varying else names[-1]
        fixed = ", ".join(f"{n} {_number(rows[0]['entries'][n])}" for n in names
                          if n != factor)
        found[factor + (f" ({fixed})" if fixed else "")] = (factor, rows)
    return found


def edges(records: list[dict]) -> dict:
    """Per factor group (factor_groups): the first value, in the sweep's order, at which
    the loop diverged (None: none)."""
    found = {}
    for label, (factor, rows) in factor_groups(records).items():
        found[label] = next((r["entries"][factor] for r in rows if r["status"] != "ok"),
                            None)
    return found


def _scaled(rows: list[dict], factor: str) -> bool:
    """Whether the factor's entries are scale factors (the values set differ)."""
    return any(r["set"].get(factor, r["entries"][factor]) != r["entries"][factor]
               for r in rows)


def figure(records: list[dict]):
    """EE position and attitude RMS along each factor group (a log axis when its
    values span a decade), diverged samples drawn at the top, the edge a dotted line;
    None without such factors."""
    groups = factor_groups(records)
    if not groups:
        return None
    plt = _pyplot()
    from matplotlib.ticker import NullFormatter
    cols = min(3, len(groups))
    count_rows = math.ceil(len(groups) / cols)
    fig, axes = plt.subplots(count_rows, cols, figsize=(max(4.2 * cols, 7.0),
                                                         3.0 * count_rows + 0.6),
                             squeeze=False)
    found = edges(records)
    for ax, (label, (factor, mine)) in zip(axes.flat, groups.items()):
        x = np.array([r["entries"][factor] for r in mine], dtype=float)
        ok = np.array([r["status"] == "ok" for r in mine])
        pos = np.array([(r["position_rms_m"] or math.nan) * 100.0 for r in mine])
        att = np.array([math.degrees(r["attitude_rms_rad"] or math.nan) for r in mine])
        right = ax.twinx()
        ax.plot(x[ok], pos[ok], "o-", color="tab:blue")
        right.plot(x[ok], att[ok], "s--", color="tab:orange")
        top = float(np.nanmax(pos[ok])) if ok.any() else 1.0
        top_right = float(np.nanmax(att[ok])) if ok.any() else 1.0
        if (~ok).any():
            ax.plot(x[~ok], np.full(int((~ok).sum()), 1.1 * top), "x", color="tab:red",
                    markersize=10, markeredgewidth=2)
        if found[label] is not None:
            ax.axvline(found[label], color="tab:red", linestyle=":")
        positive = x[x > 0]
        if positive.size == x.size and positive.max() / positive.min() >= 10:
            ax.set_xscale("log")
        ax.set_xticks(x)
        ax.set_xticklabels([_number(v) for v in x])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel(label + (" (x the scenario's)" if _scaled(mine, factor) else ""),
                      fontsize=8)
        ax.set_ylabel("EE position RMS (cm)", fontsize=8, color="tab:blue")
        right.set_ylabel("EE attitude RMS (deg)", fontsize=8, color="tab:orange")
        ax.set_ylim(0.0, 1.25 * top if top > 0 else 1.0)
        right.set_ylim(0.0, 1.25 * top_right if top_right > 0 else 1.0)
        ax.tick_params(labelsize=7)
        right.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(groups):]:
        ax.set_visible(False)
    fig.suptitle("tracking error against each sensor factor, the others the scenario's:\n"
                 "EE position RMS (o, left), EE attitude RMS (s, right); x: diverged, "
                 "dotted: the edge", fontsize=9)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.5 / (3.0 * count_rows + 0.6)))
    return fig


__all__ = ["factor_rows", "factor_table", "factor_groups", "edges", "figure"]
