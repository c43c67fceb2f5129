"""The contact rig: the paper's law holds the tool against a wall, its target pose 1 cm
beyond the wall's face, for 10 s; for each pair stiffness (and contact model) the wall
time of the run and the contact force's level, noise and ringing.

    python benchmarks/bench_contact.py [--stiffness 2.5e3 1e4 4e4] [--duration 10]
        [--contact_model point] [--max_step 0.0009765625] [--integral] [--out FILE]

The rig: the shipped ``steep_waypoints`` start (end effector at (1.35, 0, 0), attitude
level), a tool of radius 1 cm 5 cm ahead of the end effector (its tip 6 cm ahead, at
x = 1.41 m), a wall whose face is at x = 1.43 m; the target pose moves 3 cm along x over
[1, 3] s (tip 1 cm inside the face) and holds. No disturbance; the paper's 20 % model
error, lag and delay on. Without --integral the law's integral gains are 0 (with them the
integrators push until the tip is 1 cm inside the wall: a force of k * 1 cm, beyond what
a platform of the paper's class can hold sideways for the stiffer walls). The tool and
the wall get the same stiffness 2k (so the pair's is k) and dissipation.

Reported over [4 s, duration]: the mean normal force, its standard deviation (noise),
the frequency of its largest Fourier component,
the standard deviation of its part above 20 Hz (ringing: the force less its 50 ms moving
average), the same over [1 s, 4 s] (the impact), the peak force over the run, the largest |sensor - contact results|, the run's
wall time (median of --runs), and the analytic contact frequency sqrt(k / m_eff) dt.
"""

import argparse
import json
import statistics
import time

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from drake_aerial.scenario import load_scenario
from drake_aerial.simulation.run import simulate

FACE_X = 1.43
RIG = """{{trajectory: !WaypointTrajectory {{times: [0, 1, 3, {duration}],
  positions: [[1.35, 0, 0], [1.35, 0, 0], [1.38, 0, 0], [1.38, 0, 0]],
  rpy: [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]}},
initial_base_position: [0.9693571211807412, 0.0, 0.03246256865191301],
initial_joints: [-0.2, 0.2], disturbance: null, duration: {duration},
log_period: 0.0009765625, {gains}
simulator_config: {{max_step_size: {max_step}}},
environment: {{contact_model: {model}, stiction_tolerance: {stiction},
  walls: [{{position: [{wall_x}, 0, 0], size: [0.1, 1, 1], stiffness: {k2},
            dissipation: {d}, hydroelastic_modulus: {modulus}}}],
  tool: {{radius: 0.01, offset: [0.05, 0, 0], stiffness: {k2}, dissipation: {d},
          hydroelastic_modulus: {modulus}}}}}}}"""
NO_INTEGRAL = "controller: {ki: [0.0, 0.0, 0.0], ki_r: [0.0, 0.0]},"


def rig_scenario(k: float, *, duration: float, model: str, max_step: float,
                 integral: bool, dissipation: float, stiction: float, modulus: float,
                 face_x: float = FACE_X):
    text = RIG.format(duration=duration, gains="" if integral else NO_INTEGRAL,
                      max_step=max_step, model=model, stiction=stiction,
                      wall_x=face_x + 0.05, k2=2 * k, d=dissipation, modulus=modulus)
    return load_scenario(scenario_name="paper", scenario_text=text)


def effective_mass(closed_loop) -> float:
    """The plant's effective mass (kg) at the tool tip along the wall's normal (x) at the
    start, 1 / (n^T J M^-1 J^T n) (J the tip's translational Jacobian), and the smallest
    over all directions."""
    plant = closed_loop.plant
    context = plant.CreateDefaultContext()
    tip = closed_loop.scenario.environment.tool
    from drake_aerial.model.environment import tool_tip_in_tool_frame
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, plant.GetBodyByName("tool").body_frame(),
        tool_tip_in_tool_frame(tip), plant.world_frame(), plant.world_frame())
    M = plant.CalcMassMatrix(context)
    n = np.array([1.0, 0.0, 0.0])
    mobility = J @ np.linalg.solve(M, J.T)
    return float(1.0 / (n @ mobility @ n)), float(1.0 / np.max(np.linalg.eigvalsh(mobility)))


def force_statistics(result, window_start: float) -> dict:
    t, sensed = result.logs["contact_force_W"]
    _, true = result.logs["contact_force_true_W"]
    inside = t >= window_start
    normal = sensed[inside, 0]
    width = max(1, int(round(0.05 / (t[1] - t[0]))))
    smooth = np.convolve(normal, np.ones(width) / width, mode="same")
    core = slice(width, len(normal) - width)
    onset = (t >= 1.0) & (t < window_start)
    approach = sensed[onset, 0]
    approach_smooth = np.convolve(approach, np.ones(width) / width, mode="same")
    spectrum = np.abs(np.fft.rfft(normal - np.mean(normal)))
    frequencies = np.fft.rfftfreq(len(normal), t[1] - t[0])
    return {"mean_normal_N": float(np.mean(normal)), "std_normal_N": float(np.std(normal)),
            "dominant_hz": float(frequencies[np.argmax(spectrum)]),
            "ringing_std_N": float(np.std((normal - smooth)[core])),
            "onset_ringing_std_N": float(np.std((approach - approach_smooth)[core])),
            "peak_N": float(np.max(np.linalg.norm(sensed, axis=1))),
            "sensor_minus_true_max_N": float(np.max(np.abs(sensed - true))),
            "diverged": bool(result.diverged), "sim_time": float(result.sim_time)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stiffness", type=float, nargs="+", default=[2.5e3, 1e4, 4e4])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--contact_model", default="point")
    parser.add_argument("--max_step", type=float, default=1.0 / 1024.0)
    parser.add_argument("--dissipation", type=float, default=5.0)
    parser.add_argument("--stiction", type=float, default=0.01)
    parser.add_argument("--modulus", type=float, default=1e6)
    parser.add_argument("--integral", action="store_true")
    parser.add_argument("--face_x", type=float, default=FACE_X,
                        help="the wall's face (m); beyond 1.44 the tool never touches it")
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--out")
    args = parser.parse_args()
    rows = []
    for k in args.stiffness:
        scenario = rig_scenario(k, duration=args.duration, model=args.contact_model,
                                max_step=args.max_step, integral=args.integral,
                                dissipation=args.dissipation, stiction=args.stiction,
                                modulus=args.modulus, face_x=args.face_x)
        walls = []
        for _ in range(args.runs):
            start = time.perf_counter()
            try:
                result = simulate(scenario)
            except RuntimeError as e:
                row = {"stiffness": k, "failed": " ".join(str(e).split())[:200]}
                break
            walls.append(time.perf_counter() - start)
        else:
            m_eff, m_min = effective_mass(result.closed_loop)
            row = {"stiffness": k, "wall_time_s": statistics.median(walls),
                   "m_eff_kg": m_eff, "m_eff_min_kg": m_min,
                   "contact_hz": float(np.sqrt(k / m_eff) / (2 * np.pi)),
                   "omega_dt": float(np.sqrt(k / m_eff) * args.max_step),
                   **force_statistics(result, min(4.0, 0.5 * args.duration))}
        row.update(contact_model=args.contact_model, max_step=args.max_step,
                   dissipation=args.dissipation, stiction=args.stiction)
        print(json.dumps(row), flush=True)
        rows.append(row)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
