"""Find the damping γ for which the seed's gas (N = 64, KE 10, no kicks) cools from T = 10 to
T = 1 in about 68 time units, the cooling the seed's author estimated.

Method: for each γ run the scene with stop_temperature_fraction = 0.1 and read the time at which
T first reaches 1; bisect log γ until that time is within 2 % of 68. γ is a run-time number,
so the kernel compiles once. The time to T = 1 fluctuates from seed to seed (a gas of 64 grains),
so it is averaged over the seeds given.

    python scripts/tune_cooling.py [--seeds 1 2 3 4]
"""

import argparse
import math

import numpy as np

from granmd import config
from granmd.engine import Status
from granmd.simulation import Simulation

TARGET = 68.0


def time_to_tenth(gamma: float, seed: int) -> float:
    sc = config.load_scene(None, [f"dynamics.damping={gamma}", f"run.seed={seed}",
                                  "run.stop_temperature_fraction=0.1", "run.steps=2000000",
                                  "output.steps_per_display=1000000", "output.observables_every=10"])
    sim = Simulation(sc, threads=1)
    sim.start()
    rows = []
    status = sim.run_until(2_000_000, lambda batch: rows.append(batch.rows))
    if status.is_fault:
        raise RuntimeError(f"fault at γ = {gamma}: {status.description}")
    if status != Status.STOP_TEMPERATURE:
        return math.inf
    return float(rows[-1][-1, sim.observable_columns.index("time")])


def mean_time(gamma, seeds):
    times = [time_to_tenth(gamma, s) for s in seeds]
    return float(np.mean(times)), float(np.std(times) / math.sqrt(len(times)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6])
    args = ap.parse_args()
    lo, hi = 0.1, 100.0  # time to T = 1 falls as γ grows
    print("| γ | mean time to T = 1 | standard error |")
    print("|---|---|---|")
    for _ in range(14):
        mid = math.sqrt(lo * hi)
        t, err = mean_time(mid, args.seeds)
        print(f"| {mid:.4g} | {t:.4g} | {err:.2g} |", flush=True)
        if abs(t - TARGET) < 0.02 * TARGET:
            break
        if t > TARGET:
            lo = mid
        else:
            hi = mid
    print(f"\nγ = {mid:.3g} cools T from 10 to 1 in {t:.3g} ± {err:.2g} time units "
          f"(seeds {args.seeds})")


if __name__ == "__main__":
    main()
