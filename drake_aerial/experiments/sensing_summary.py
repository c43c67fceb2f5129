"""The summary of a sweep over sensor factors (Sweep.sensors): one row per sample with
the factor it sets and its value, and a figure of the tracking error against each
factor with the edge of stability (the first value of the factor's list at which the
loop diverged) marked."""

from __future__ import annotations

import math

import numpy as np

from drake_aerial.simulation.figures import _pyplot


def _entries(record: dict) -> dict:
    return (record.get("parameters") or {}).get("sensor_entries") or {}


def _number(value) -> str:
    return f"{value:g}"


def factor_rows(records: list[dict]) -> list[dict]:
    """Per sample that sets sensor factors: the factor(s) ("a=v, b=w" for a product
    point), the value(s), the metrics and whether it diverged (and when)."""
    rows = []
    for record in records:
        entries = _entries(record)
        if not entries:
            continue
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
    return rows


def _cell(value, spec: str, scale: float = 1.0) -> str:
    return "n/a" if value is None else f"{value * scale:{spec}}"


def factor_table(records: list[dict]) -> list[str]:
    """The rows as a Markdown table (none without sensor factors)."""
    rows = factor_rows(records)
    if not rows:
        return []
    lines = ["| factor | value | EE RMS (cm) | EE attitude RMS (deg) | estimation position "
             "RMS (mm) | estimation attitude RMS (deg) | nees_mean | diverged |",
             "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        diverged = ("no" if row["status"] == "ok" else "failed" if row["status"] == "failed"
                    else f"at {row['stopped_at_s']:.2f} s")
        lines.append(
            f"| {row['factor']} | {row['value']} | "
            f"{_cell(row['position_rms_m'], '.3f', 100.0)} | "
            f"{_cell(row['attitude_rms_rad'], '.3f', math.degrees(1.0))} | "
            f"{_cell(row['estimation_position_rms_m'], '.3f', 1e3)} | "
            f"{_cell(row['estimation_attitude_rms_rad'], '.4f', math.degrees(1.0))} | "
            f"{_cell(row['nees_mean'], '.2f')} | {diverged} |")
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
    return any(r["set"].get(factor) != r["entries"][factor] for r in rows)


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
    fig, axes = plt.subplots(count_rows, cols, figsize=(4.2 * cols, 3.0 * count_rows),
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
    fig.suptitle("tracking error against each sensor factor, the others the scenario's: "
                 "EE position RMS (o, left), EE attitude RMS (s, right); x: diverged, "
                 "dotted: the edge", fontsize=9)
    fig.subplots_adjust(left=0.07, right=0.93, bottom=0.08, top=0.92, wspace=0.45,
                        hspace=0.5)
    return fig


__all__ = ["factor_rows", "factor_table", "factor_groups", "edges", "figure"]
