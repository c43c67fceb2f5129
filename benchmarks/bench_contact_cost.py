"""The cost of contact per derivative evaluation of the closed loop: the contact rig's
diagram (benchmarks/bench_contact.py) with the tool pressed 0.1 mm into the wall, without
an environment, with point contact and with hydroelastic contact; the median over
batches of the time of one evaluation of the diagram's time derivatives (the plant's
state touched first so that nothing is cached), and its ratio to the one without.

    python benchmarks/bench_contact_cost.py [--batches 7] [--evaluations 300]
"""

import argparse
import json
import statistics
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_contact import rig_scenario  # noqa: E402

from drake_aerial.model.environment import tool_tip_position  # noqa: E402
from drake_aerial.simulation.diagram import build_diagram  # noqa: E402


def evaluation_time(scenario, batches: int, evaluations: int, press: bool) -> float:
    closed_loop = build_diagram(scenario)
    diagram, plant = closed_loop.diagram, closed_loop.plant
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    q = plant.GetPositions(plant_context).copy()
    if press:  # move the base so the tip is 0.1 mm inside the wall's face
        tip = tool_tip_position(plant, plant_context, scenario.environment.tool)
        q[4] += 1.43 + 1e-4 - tip[0]
    derivatives = diagram.AllocateTimeDerivatives()
    times = []
    for _ in range(batches):
        start = time.perf_counter()
        for i in range(evaluations):
            q[4] += 1e-12 * (-1) ** i
            plant.SetPositions(plant_context, q)
            diagram.CalcTimeDerivatives(context, derivatives)
        times.append((time.perf_counter() - start) / evaluations)
    return statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=7)
    parser.add_argument("--evaluations", type=int, default=300)
    args = parser.parse_args()
    common = dict(duration=10.0, max_step=1 / 1024, integral=False, dissipation=5.0,
                  stiction=0.01, modulus=1e6)
    cases = {"no contact (wall 0.2 m away)": (rig_scenario(1e4, model="point", face_x=1.63,
                                                           **common), False),
             "point, k = 1e4 N/m": (rig_scenario(1e4, model="point", **common), True),
             "hydroelastic, E = 1e6 Pa": (rig_scenario(1e4, model="hydroelastic",
                                                       **common), True)}
    rows, base = {}, None
    for name, (scenario, press) in cases.items():
        seconds = evaluation_time(scenario, args.batches, args.evaluations, press)
        base = base or seconds
        rows[name] = {"us_per_evaluation": 1e6 * seconds, "ratio": seconds / base}
        print(json.dumps({name: rows[name]}), flush=True)


if __name__ == "__main__":
    main()
