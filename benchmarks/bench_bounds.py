"""The cost of the largest input each count bound of drake_aerial/bounds.py takes: time
(wall and CPU) and peak memory (ru_maxrss) of loading, building and simulating it, each
case in a fresh process (ru_maxrss is a process's high-water mark), against the paper's
scenario as the base.

    .venv/bin/python benchmarks/bench_bounds.py [--duration 1.0] [--cases walls pipes ...]

Cases: ``paper`` (the base); ``walls`` (MAX_WALLS walls) and ``pipes`` (MAX_PIPES pipes),
away from the robot; ``chain`` (a custom_model of MAX_JOINTS joints); ``model_file`` (a
URDF of a MAX_JOINTS chain and welded bodies up to MAX_MODEL_BODIES bodies,
MAX_MODEL_JOINTS joints and MAX_MODEL_GEOMETRIES geometries); ``model_file_bytes`` (the
paper's URDF padded to MAX_MODEL_FILE_BYTES); ``waypoints`` (a waypoint trajectory of
MAX_WAYPOINTS waypoints). Each simulates ``--duration`` seconds. Prints a table and
writes benchmarks/results_bounds.json.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from drake_aerial import bounds

LINK = "{mass: 0.1, inertia: [2e-5, 2.2e-4, 2.2e-4], length: 0.1, joint_axis: [0, -1, 0]}"
INERTIAL = ('<inertial><origin xyz="0.05 0 0"/><mass value="0.1"/><inertia ixx="1e-5" '
            'ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>')
BOX = '<visual><geometry><box size="0.01 0.01 0.01"/></geometry></visual>'
#: Gains of one entry for every joint channel (the paper's: two entries, for n = 2).
JOINT_GAINS = "controller: {k_r: [2.0], k_rdot: [0.1], ki_r: [2.0]}"


def _model_file(folder: Path) -> Path:
    """A URDF at every model-file bound: the paper's base, a chain of MAX_JOINTS revolute
    joints, an end effector, and bodies welded to the base up to MAX_MODEL_BODIES, the
    geometries spread over them up to MAX_MODEL_GEOMETRIES."""
    base = ('<link name="base"><inertial><mass value="1.5"/><inertia ixx="0.0294853" '
            'ixy="0" ixz="0" iyy="0.0636259" iyz="0" izz="0.0809362"/></inertial>'
            f'{BOX}</link>')
    parts, n = ['<?xml version="1.0"?>\n<robot name="bounds">', base], bounds.MAX_JOINTS
    for i in range(1, n + 1):
        parent = "base" if i == 1 else f"l{i - 1}"
        parts.append(f'<link name="l{i}">{INERTIAL}{BOX}</link><joint name="j{i}" '
                     f'type="revolute"><parent link="{parent}"/><child link="l{i}"/><origin '
                     f'xyz="{0 if i == 1 else 0.1} 0 0"/><axis xyz="0 -1 0"/></joint>')
    parts.append(f'<link name="end_effector"/><joint name="tip" type="fixed"><parent '
                 f'link="l{n}"/><child link="end_effector"/></joint>')
    bodies = n + 2
    extra = min(bounds.MAX_MODEL_BODIES - bodies, bounds.MAX_MODEL_JOINTS - (n + 1))
    geometries = bounds.MAX_MODEL_GEOMETRIES - (n + 1)
    for k in range(extra):
        count = geometries // extra + (k < geometries % extra)
        parts.append(f'<link name="w{k}"><inertial><mass value="0.001"/><inertia ixx="1e-7" '
                     'ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/></inertial>'
                     f'{BOX * count}</link><joint name="wj{k}" type="fixed"><parent '
                     f'link="base"/><child link="w{k}"/><origin xyz="0 0 {0.001 * k}"/>'
                     '</joint>')
    parts.append("</robot>\n")
    path = folder / "bounds.urdf"
    path.write_text("".join(parts))
    return path


def _padded_file(folder: Path) -> Path:
    """The paper's URDF, a comment making it MAX_MODEL_FILE_BYTES long."""
    from drake_aerial.model.plant import MODELS_DIR
    text = (MODELS_DIR / "paper_arm.urdf").read_text()
    pad = bounds.MAX_MODEL_FILE_BYTES - len(text.encode()) - len("<!---->\n")
    path = folder / "padded.urdf"
    path.write_text(text + "<!--" + " " * pad + "-->\n")
    assert path.stat().st_size == bounds.MAX_MODEL_FILE_BYTES
    return path


def scenario_text(case: str, folder: Path) -> str:
    """The case's scenario text over the paper's, or the path of a scenarios file whose
    scenario ``s`` it is (files it names written into ``folder``)."""
    file_fields = "base_body: base, end_effector_frame: end_effector"
    if case == "paper":
        return "{}"
    if case == "walls":
        walls = ", ".join(f"{{position: [{3 + 0.2 * i}, 0, 0], size: [0.1, 1, 1]}}"
                          for i in range(bounds.MAX_WALLS))
        return f"{{environment: {{walls: [{walls}]}}}}"
    if case == "pipes":
        pipes = ", ".join(f"{{position: [{-3 - 0.2 * i}, 0, 0]}}"
                          for i in range(bounds.MAX_PIPES))
        return f"{{environment: {{pipes: [{pipes}]}}}}"
    if case == "chain":
        n = bounds.MAX_JOINTS
        return (f"{{initial_joints: [{', '.join(['0.1'] * n)}], {JOINT_GAINS}, "
                f"custom_model: {{links: [{', '.join([LINK] * n)}]}}}}")
    if case == "model_file":  # (a file of its own: the robot's own gains, screw, start)
        path = folder / "scenarios.yaml"
        path.write_text(f"s: {{model_file: {{file: {_model_file(folder)}, {file_fields}}}}}\n")
        return str(path)
    if case == "model_file_bytes":
        return (f"{{model_file: {{file: {_padded_file(folder)}, {file_fields}}}, "
                "controller: {k_xi: 5.0}}")
    if case == "waypoints":
        count = bounds.MAX_WAYPOINTS
        times = ", ".join(f"{0.01 * i:.2f}" for i in range(count))
        positions = ", ".join(f"[{1e-4 * i:.4f}, 0, 0]" for i in range(count))
        rpy = ", ".join(["[0, 0, 0]"] * count)
        return (f"{{trajectory: !WaypointTrajectory {{times: [{times}], positions: "
                f"[{positions}], rpy: [{rpy}]}}}}")
    raise ValueError(f"no case {case!r}")


CASES = ("paper", "walls", "pipes", "chain", "model_file", "model_file_bytes", "waypoints")


def one_case(case: str, duration: float) -> dict:
    """Loads, builds and simulates the case in this process: seconds of each stage (wall,
    and the process's CPU for the whole) and the peak resident memory (MB)."""
    from drake_aerial.scenario import load_scenario
    from drake_aerial.simulation.diagram import build_diagram
    from drake_aerial.simulation.run import simulate
    with tempfile.TemporaryDirectory() as folder:
        text = scenario_text(case, Path(folder))
        cpu, start = time.process_time(), time.perf_counter()
        scenario = (load_scenario(filename=text, scenario_name="s") if text.endswith(".yaml")
                    else load_scenario(scenario_text=text))
        scenario.duration, scenario.metrics_window_start = duration, 0.0
        loaded = time.perf_counter()
        closed_loop = build_diagram(scenario)
        built = time.perf_counter()
        result = simulate(scenario, closed_loop=closed_loop)
        done = time.perf_counter()
    return {"load_s": loaded - start, "build_s": built - loaded, "simulate_s": done - built,
            "total_s": done - start, "cpu_s": time.process_time() - cpu,
            "diverged": bool(result.diverged), "sim_time_s": float(result.sim_time),
            "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=CASES)
    parser.add_argument("--case", default=None, help=argparse.SUPPRESS)  # (one, here)
    parser.add_argument("--out", default=str(Path(__file__).with_name("results_bounds.json")))
    args = parser.parse_args(argv)
    if args.case is not None:
        print(json.dumps(one_case(args.case, args.duration)))
        return 0
    results = {}
    for case in ["paper"] + [c for c in args.cases if c != "paper"]:
        run = subprocess.run([sys.executable, __file__, "--case", case, "--duration",
                              str(args.duration)], capture_output=True, text=True, check=True)
        results[case] = json.loads(run.stdout.strip().splitlines()[-1])
        r = results[case]
        print(f"{case:<17} load {r['load_s']:6.2f} s  build {r['build_s']:6.2f} s  simulate "
              f"{r['simulate_s']:7.2f} s  (CPU {r['cpu_s']:7.2f} s)  peak "
              f"{r['max_rss_mb']:6.0f} MB{'  diverged' if r['diverged'] else ''}", flush=True)
    Path(args.out).write_text(json.dumps({"duration_s": args.duration, "cases": results},
                                         indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
