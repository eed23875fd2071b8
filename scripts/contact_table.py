"""The e table of the contact laws: the coefficient of restitution of a head-on pair, measured in
the engine (granmd.contact_table.head_on: the scene's own kernel, two grains from touching until
apart), against the speed (0.25, 1 and 4 × the impact speed) and the pair of sizes (small–small,
small–large, large–large of a 1 : 1.4 mixture, masses by area), for wca (γ chosen for e = 0.9 by
granmd.restitution), hooke and hertz (dynamics.restitution = 0.9). Each entry is e averaged over
16 phases of the step at which the contact begins, with the phase scatter (min–max).

    python scripts/contact_table.py                                   # print the table
    python scripts/contact_table.py --docs docs/generated/contact_table.md
    python scripts/contact_table.py --phases 4                        # a quicker look

The scene: 1 : 1.4 grains, initial_ke = 1 (impact speed u = √2 of each grain in the pair's
centre-of-mass frame), dt = 10⁻³, e = 0.9; hooke and hertz with contact.collision_time = 0.05
(k_n from the base pair; hertz at the impact speed).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from docs_output import Recorder

from granmd import contact_table
from granmd.config import load_scene
from granmd.contact_numbers import normal_stiffness

BASE = ['grains.dispersity="bidisperse"', "grains.size_ratio=1.4", "system.n_particles=128",
        "system.lx=20", "system.ly=20", "system.initial_ke=1", "dynamics.restitution=0.9"]


def scenes() -> list[tuple[str, object, str]]:
    """(model, scene measured, what sets its dashpot)."""
    from granmd.restitution import choose_gamma

    wca = load_scene(None, BASE)
    chosen = choose_gamma(wca)
    fixed = load_scene(None, [*BASE, "dynamics.restitution=0", f"dynamics.damping={chosen.gamma!r}"])
    out = [("wca", fixed, f"γ = {chosen.gamma:.7g} (granmd.restitution: phase-averaged e = 0.9 "
                          f"for the base pair at the impact speed)")]
    for model in ("hooke", "hertz"):
        sc = load_scene(None, [*BASE, f'contact.model="{model}"'])
        out.append((model, sc, f"k_n = {normal_stiffness(sc):.6g}, e = 0.9 "
                               f"({'coeff_restitution' if model == 'hooke' else 'Tsuji, √2·α(e)'})"))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--phases", type=int, default=16, help="phases of the contact's start")
    ap.add_argument("--docs", metavar="FILE", help="also write the table to FILE")
    args = ap.parse_args()
    with Recorder(args.docs):
        measured = scenes()
        u = contact_table._speed(measured[0][1])
        print(f"Head-on e of a pair of the 1 : 1.4 mixture, measured in each law's kernel at dt = "
              f"10⁻³, impact speed u = {u:.6g} (each grain, centre-of-mass frame); each entry the "
              f"mean over {args.phases} phases of the step at which contact begins, with the "
              f"phases' min–max.\n")
        for model, _, how in measured:
            print(f"- {model}: {how}")
        print("\n| law | pair | d₁/r_c | d₂/r_c | speed | e (phase mean) | phase min–max |"
              "\n|---|---|---|---|---|---|---|")
        spread = {}
        for model, sc, _ in measured:
            for name, a, b in contact_table.size_pairs(sc):
                for factor in contact_table.TABLE_FACTORS:
                    es = np.array([contact_table.head_on(sc, factor * u, (a, b), k / args.phases)
                                   for k in range(args.phases)])
                    spread.setdefault(model, []).append(es.mean())
                    print(f"| {model} | {name} | {a:.4g} | {b:.4g} | {factor:g} u | "
                          f"{es.mean():.5f} | {es.min():.5f}–{es.max():.5f} |", flush=True)
                    print(f"{model} {name} {factor}: {es.mean():.6f}", file=sys.stderr)
        print("\nAcross the 9 entries of each law (pairs × speeds), the phase means span:\n")
        for model, means in spread.items():
            lo, hi = min(means), max(means)
            print(f"- {model}: {lo:.5f} … {hi:.5f} (largest |e − 0.9| = "
                  f"{max(abs(m - 0.9) for m in means):.1e})")


if __name__ == "__main__":
    main()
