"""The scene of a hooke cooling gas, run and analysed: configs/hooke-cooling.toml (a 1 : 1.4
mixture at area fraction 0.3 with Hooke contacts, e = 0.9 for every pair and speed), Haff's τ
against the kinetic theory of inelastic hard disks for that law (granmd/analysis/
kinetic_theory.py: e = 0.9, the spring's Barker–Henderson distances), over several seeds; and the
same scene with hertz contacts (``--set contact.model="hertz"``: k_n from the same 0.02τ
collision of two base grains, at the impact speed √20).

    python scripts/contact_scenes.py                                 # print the table
    python scripts/contact_scenes.py --docs docs/generated/contact_scenes.md
    python scripts/contact_scenes.py --seeds 1 --steps 4000          # a quick look

Each seed is run by ``granmd run`` in a temporary directory and read back by ``granmd analyze``'s
own analysis (``granmd.analysis.report.analyse_file``). Beside it: the theory with the contact
distance d_ab itself (no Barker–Henderson shift), fitted the same way, to show the size of the
correction; and the run's cooling rate A = 2·d(T^{-1/2})/dt over three windows against the
theory's A(T) at their mean T.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
from pathlib import Path

import numpy as np

from docs_output import Recorder
from size_scenes import run

from granmd.analysis.cooling import Cooling
from granmd.analysis.kinetic_theory import HaffPrediction, spring_softness
from granmd.analysis.report import analyse_file
from granmd.io import layout
from granmd.io.reader import RunFile

CONFIG = "hooke-cooling.toml"
#: (law, the --set keys that make it from CONFIG).
LAWS = (("hooke", []), ("hertz", ['contact.model="hertz"']))
#: Windows (fractions of the run's duration) of the local cooling rate.
WINDOWS = ((0.0, 0.1), (0.1, 0.4), (0.4, 1.0))


def theory(f: RunFile, contact, times, values, fit: Cooling) -> tuple[HaffPrediction, float]:
    """(the prediction, its τ fitted as the run's) for ``contact`` (model, k_n)."""
    e = float(f.group_attrs(layout.CONTACT)["restitution"])
    pred = HaffPrediction(lambda s, m, en: e, contact=contact).compute(
        f.diameters(), f.masses(), f.box[0] * f.box[1], float(values[0]), f.diameter)
    tau = Cooling(fit.t_from, fit.t_to).compute(times, pred.temperature(times - times[0])).haff_tau
    return pred, tau


def seed_row(out: Path) -> dict:
    res = analyse_file(out).result["temperature"]
    with RunFile(out) as f:
        law = f.group_attrs(layout.CONTACT)
        kn = float(law["kn"])
        temp = f.observable("temperature")
        times, values = np.asarray(temp.time, float), np.asarray(temp.value, float)
        fit = Cooling().compute(times, values)
        model = str(law["model"])
        pred, tau_bh = theory(f, (model, kn), times, values, fit)
        _, tau_d = theory(f, (model, math.inf), times, values, fit)
        rates = []
        for lo, hi in WINDOWS:
            m = (times >= lo * times[-1]) & (times <= hi * times[-1])
            slope = np.polyfit(times[m], values[m] ** -0.5, 1)[0]
            rates.append(2.0 * slope / pred.cooling_rate(float(values[m].mean())))
        d_small = float(f.diameters().min())
        shift = tuple(spring_softness(model, kn, 0.25 * d_small, t) / d_small
                      for t in (values[0], values[-1]))
        phi = float((math.pi / 4 * f.diameters() ** 2).sum() / (f.box[0] * f.box[1]))
    return {"t": res, "model": model, "kn": kn, "tau_bh": tau_bh, "tau_d": tau_d, "rates": rates,
            "shift": shift, "phi": phi, "T0": values[0], "T1": values[-1], "end": times[-1]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds of the cooling scene")
    ap.add_argument("--steps", type=int, default=0, help="run.steps (0: the scene's)")
    ap.add_argument("--docs", metavar="FILE", help="also write the tables to FILE")
    args = ap.parse_args()
    extra = [f"run.steps={args.steps}"] if args.steps else []
    with tempfile.TemporaryDirectory() as d, Recorder(args.docs):
        rows = {}
        for law, sets in LAWS:
            for seed in range(1, args.seeds + 1):
                out = Path(d) / f"{law}-cooling-{seed}.h5"
                run(CONFIG, out, seed, [*sets, *extra])
                rows.setdefault(law, []).append(seed_row(out))
        print(f"`configs/{CONFIG}`: N = 1024, 1 : 1.4, area fraction {rows['hooke'][0]['phi']:.3f}, "
              f"e = 0.9; hertz: the same with `--set contact.model=\"hertz\"`. The spring's "
              f"Barker–Henderson shift (of the small–small pair, in its diameter) at T0 and at "
              f"the end:\n")
        for law, rs in rows.items():
            r0 = rs[0]
            print(f"- {law}: k_n = {r0['kn']:.6g}; T from {r0['T0']:.4g} to ≈ {r0['T1']:.3g} over "
                  f"{r0['end']:.4g}τ; shift {r0['shift'][0]:.2%} → {r0['shift'][1]:.2%}")
        print("\n| law | seed | fitted τ | R² (log T) | theory τ at T0 | theory τ, same fit | fitted / "
              "theory | theory without the BH shift: fitted / theory | A_run / A_theory, "
              "first 10 % · 10–40 % · 40–100 % of the run |\n|---|---|---|---|---|---|---|---|---|")
        for law, rs in rows.items():
            for seed, r in enumerate(rs, 1):
                t = r["t"]
                print(f"| {law} | {seed} | {t['haff_tau']:.4g} ± {t['haff_tau_err']:.2g} | "
                      f"{t['haff_r2']:.4f} | {t['haff_tau_start_theory']:.4g} | "
                      f"{t['haff_tau_theory']:.4g} | {t['haff_tau_over_theory']:.3f} | "
                      f"{t['haff_tau'] / r['tau_d']:.3f} | "
                      f"{' · '.join(f'{x:.3f}' for x in r['rates'])} |", flush=True)
            if len(rs) > 1:
                ratios = [r["t"]["haff_tau_over_theory"] for r in rs]
                plain = [r["t"]["haff_tau"] / r["tau_d"] for r in rs]
                print(f"| {law} | median of {len(rs)} | | | | | {statistics.median(ratios):.3f} | "
                      f"{statistics.median(plain):.3f} | |")


if __name__ == "__main__":
    main()
