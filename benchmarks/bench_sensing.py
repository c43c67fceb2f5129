"""Benchmark: `paper_sensed` against `paper`, and what the sensed loop's structure costs.

    .venv/bin/python benchmarks/bench_sensing.py [--runs 5] [--duration 10] [--out FILE]

In one process, in interleaved rounds (so that the shared machine's load falls on all
alike): `paper` and `paper_sensed`, each on the block diagram and on the fused controller;
the CPU time of each simulation (this process's: what the machine's other load does not
inflate), medians, and the ratio `paper_sensed` / `paper` per implementation.

Then where `paper_sensed`'s extra time goes:

- the sensing systems' Python callbacks (the IMU's sampler, the encoders, motion capture,
  the estimator's ticks and its outputs), each timed exclusive of the callbacks it
  triggers in other systems: calls and CPU per simulated second;
- the integration: the sensors' samples are events of their own (the IMU at 1 kHz falls
  between the 1024 Hz control ticks), and each event ends a fixed step. The no-Python
  floor of `bench_paper.py` (the paper's command replayed into the same plant) is run
  twice on the same integrator: as it is, and with C++ systems sampling at the sensors'
  rates (Drake's Gyroscope and Accelerometer on the base through a ZeroOrderHold at the
  IMU's rate, ZeroOrderHolds of the plant state at the pose sensor's and the encoders'
  rates): the difference is what the sensed event sequence costs the integrator and
  Drake's event handling with no Python in it;
- the least cost of one Python event: empty Python systems with one periodic update each.

A lower bound for any `paper_sensed` whose sensors and estimator are Python systems
sampling at these rates: `paper`'s CPU (fused), plus the difference of the two floors,
plus the sensing systems' periodic updates per second times the least cost of one
(their output callbacks counted at nothing). Printed with its ratio to `paper`. Results
also go to a JSON file.
"""

import argparse
import collections
import json
import statistics
import time
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.primitives import ZeroOrderHold
from pydrake.systems.sensors import Accelerometer, Gyroscope

from bench_paper import _floor_run, _Timers, empty_python_systems_cost
from drake_aerial.scenario import load_scenario, resolve
from drake_aerial.simulation.diagram import build_diagram
from drake_aerial.simulation.run import simulate
from drake_aerial.systems.imu import ImuSampler
from drake_aerial.systems.joint_encoders import JointEncoders
from drake_aerial.systems.pose_sensor import PoseSensor
from drake_aerial.systems.state_estimator import StateEstimator

#: The sensing systems' Python callbacks: (class, method, whether it is a periodic update).
CALLBACKS = {
    "imu sampler": (ImuSampler, "_tick", True),
    "joint encoders": (JointEncoders, "_tick", True),
    "pose sensor": (PoseSensor, "_tick", True),
    "estimator: IMU tick": (StateEstimator, "_base_tick", True),
    "estimator: joint tick": (StateEstimator, "_joint_tick", True),
    "estimator: estimated_state": (StateEstimator, "_calc_state", False),
    "estimator: covariance_diagonal": (StateEstimator, "_calc_covariance", False),
}
IMPLEMENTATIONS = ("blocks", "fused")


def _run(name: str, duration: float, implementation: str) -> dict:
    scenario = load_scenario(scenario_name=name)
    scenario.duration = duration
    scenario.controller.implementation = implementation
    closed_loop = build_diagram(scenario)
    cpu = time.process_time()
    result = simulate(scenario, closed_loop=closed_loop)
    cpu = time.process_time() - cpu
    assert not result.diverged and result.sim_time == duration, name
    return {"cpu": cpu, "steps": result.simulator.get_integrator().get_num_steps_taken(),
            "result": result}


def _instrumented(duration: float) -> _Timers:
    """One fused `paper_sensed` run with the sensing callbacks timed (patched before the
    systems are built: they declare their bound methods)."""
    timers = _Timers()
    originals = []
    for block, (cls, name, _) in CALLBACKS.items():
        original = cls.__dict__[name]
        originals.append((cls, name, original))
        setattr(cls, name, timers.wrap(block, original))
    try:
        _run("paper_sensed", duration, "fused")
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)
    return timers


def _sensor_holds(sensed):
    """``extra`` for the floor: C++ systems sampling the plant at the sensed scenario's
    sensor rates (the IMU's readings computed by Drake's sensors)."""
    resolved = resolve(sensed)
    sensors, period = sensed.sensors, sensed.controller.control_period

    def extra(builder, plant):
        body = plant.GetBodyByName(resolved.names.base_body)
        gravity = np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        gyroscope = builder.AddSystem(Gyroscope(body, RigidTransform()))
        accelerometer = builder.AddSystem(Accelerometer(body, RigidTransform(), gravity))
        for sensor in (gyroscope, accelerometer):
            builder.Connect(plant.get_body_poses_output_port(),
                            sensor.get_body_poses_input_port())
            builder.Connect(plant.get_body_spatial_velocities_output_port(),
                            sensor.get_body_velocities_input_port())
        builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                        accelerometer.get_body_accelerations_input_port())
        for sensor in (gyroscope, accelerometer):
            hold = builder.AddSystem(ZeroOrderHold(sensors.imu.period, 3))
            builder.Connect(sensor.get_measurement_output_port(), hold.get_input_port())
        size = plant.get_state_output_port().size()
        for hold_period in (sensors.pose_sensor.period, period):
            hold = builder.AddSystem(ZeroOrderHold(hold_period, size))
            builder.Connect(plant.get_state_output_port(), hold.get_input_port())

    return extra


def _median(values):
    return statistics.median(values)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results_sensing.json"))
    args = parser.parse_args()
    duration = args.duration
    cases = [(name, implementation) for implementation in IMPLEMENTATIONS
             for name in ("paper", "paper_sensed")]
    for name, implementation in cases:  # warm-up: numba's cache, Drake's first allocations
        _run(name, 0.2, implementation)
    paper = load_scenario(scenario_name="paper")
    paper.duration = duration
    sensed = load_scenario(scenario_name="paper_sensed")
    reference = _run("paper", duration, "fused")["result"]
    _floor_run(paper, reference)  # warm-up
    runs = collections.defaultdict(list)
    instrumented = []
    for _ in range(args.runs):  # interleaved
        for name, implementation in cases:
            runs[name, implementation].append(_run(name, duration, implementation))
        runs["floor"].append(_floor_run(paper, reference))
        runs["sensed floor"].append(_floor_run(paper, reference, extra=_sensor_holds(sensed)))
        instrumented.append(_instrumented(duration))
    empty_period = sensed.sensors.imu.period
    empty_count = 4
    empty = [empty_python_systems_cost(empty_period, duration, empty_count)
             for _ in range(args.runs)]

    results = {"duration_s": duration, "runs": args.runs, "cpu_median_s": {},
               "steps_per_simulated_s": {}}
    for key, values in runs.items():
        label = key if isinstance(key, str) else f"{key[0]} ({key[1]})"
        results["cpu_median_s"][label] = _median(r["cpu"] for r in values)
        results["steps_per_simulated_s"][label] = values[0]["steps"] / duration
    cpu = results["cpu_median_s"]
    results["ratio_sensed_over_paper"] = {
        implementation: cpu[f"paper_sensed ({implementation})"] / cpu[f"paper ({implementation})"]
        for implementation in IMPLEMENTATIONS}
    callbacks = {}
    for block, (_, _, periodic) in CALLBACKS.items():
        seconds = _median(t.seconds[block] for t in instrumented)
        calls = instrumented[0].calls[block]
        callbacks[block] = {"calls_per_simulated_s": calls / duration,
                            "cpu_us_per_call": seconds / calls * 1e6 if calls else 0.0,
                            "cpu_ms_per_simulated_s": seconds / duration * 1e3,
                            "periodic_update": periodic}
    results["callbacks"] = callbacks
    event_cost = _median(empty) / (empty_count * duration / empty_period)
    results["empty_python_event_cpu_us"] = event_cost * 1e6
    events_per_s = sum(c["calls_per_simulated_s"] for c in callbacks.values()
                       if c["periodic_update"])
    floor_difference = cpu["sensed floor"] - cpu["floor"]
    bound = cpu["paper (fused)"] + floor_difference + events_per_s * duration * event_cost
    results["lower_bound"] = {
        "sensed_floor_minus_floor_cpu_s": floor_difference,
        "python_updates_per_simulated_s": events_per_s,
        "cpu_s": bound, "ratio_to_paper_fused": bound / cpu["paper (fused)"]}
    _print(results)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2, allow_nan=False) + "\n")
    print(f"wrote {args.out}")


def _print(results):
    duration = results["duration_s"]
    print(f"{duration:g} s simulated, CPU medians of {results['runs']} interleaved runs:")
    for label, seconds in results["cpu_median_s"].items():
        steps = results["steps_per_simulated_s"][label]
        print(f"  {label:24s} {seconds:7.3f} s   ({steps:.0f} steps per simulated s)")
    for implementation, ratio in results["ratio_sensed_over_paper"].items():
        print(f"paper_sensed / paper ({implementation}): {ratio:.2f}")
    print("the sensing callbacks (fused paper_sensed), exclusive CPU:")
    for block, c in results["callbacks"].items():
        print(f"  {block:32s} {c['calls_per_simulated_s']:7.0f} calls/s "
              f"{c['cpu_us_per_call']:7.1f} us/call {c['cpu_ms_per_simulated_s']:7.1f} ms/s")
    bound = results["lower_bound"]
    print(f"least CPU of a Python periodic update: {results['empty_python_event_cpu_us']:.2f} us")
    print(f"sensed floor - floor: {bound['sensed_floor_minus_floor_cpu_s']:.3f} s; Python "
          f"updates {bound['python_updates_per_simulated_s']:.0f} per simulated s")
    print(f"lower bound with Python sensing systems at these rates: {bound['cpu_s']:.3f} s, "
          f"{bound['ratio_to_paper_fused']:.2f} x paper (fused)")


if __name__ == "__main__":
    main()
