"""The scenes of grains of several sizes, run and analysed: configs/bidisperse-cooling.toml
(Haff's law against the kinetic theory of inelastic hard disks, beside the seed's one-size
cooling gas) and configs/bidisperse-silo.toml (flow through the aperture).

    python scripts/size_scenes.py                                  # print the tables
    python scripts/size_scenes.py --docs docs/generated/size_scenes.md
    python scripts/size_scenes.py --seeds 3                        # cooling over 3 seeds

Each scene is run by ``granmd run`` in a temporary directory and read back by ``granmd
analyze``'s own analysis (``granmd.analysis.report.analyse_file``).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from docs_output import Recorder

from granmd.analysis.report import analyse_file
from granmd.io import layout
from granmd.io.reader import RunFile

ROOT = Path(__file__).resolve().parent.parent


def run(config: str, out: Path, seed: int, sets: list[str] = ()) -> None:
    """``granmd run configs/CONFIG`` into ``out`` with ``run.seed`` and the ``--set`` keys."""
    more = [a for key in sets for a in ("--set", key)]
    done = subprocess.run([sys.executable, "-m", "granmd", "run", str(ROOT / "configs" / config),
                           "-q", "--set", f"output.path={out}", "--set", f"run.seed={seed}", *more],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{config}: granmd run failed: {done.stderr.strip()}")


def cooling_rows(config: str, seeds: int, tmp: Path) -> list[str]:
    rows = []
    for seed in range(1, seeds + 1):
        out = tmp / f"{Path(config).stem}-{seed}.h5"
        run(config, out, seed)
        t = analyse_file(out).result["temperature"]
        with RunFile(out) as f:
            rec = f.group_attrs(layout.RESTITUTION)
            n, d = f.n_particles, f.diameters()
            kind = "one size" if not f.polydisperse else "1 : 1.4"
            gamma = rec.get("gamma", f.parameter("dynamics.damping"))
            phi = float((3.141592653589793 / 4 * d**2).sum() / (f.box[0] * f.box[1]))
        rows.append((config, seed, n, kind, phi, gamma, t))
    out = []
    for config, seed, n, kind, phi, gamma, t in rows:
        out.append(f"| `{config}` | {seed} | {n} | {kind} | {phi:.3f} | {gamma:.6g} | "
                   f"{t['haff_tau']:.4g} ± {t['haff_tau_err']:.2g} | {t['haff_r2']:.4f} | "
                   f"{t['haff_tau_start_theory']:.4g} | {t['haff_tau_theory']:.4g} | "
                   f"{t['haff_tau_over_theory']:.3f} |")
    if len(rows) > 1:
        ratios = [r[-1]["haff_tau_over_theory"] for r in rows]
        out.append(f"| `{rows[0][0]}` | median of {len(rows)} | | | | | | | | | "
                   f"{statistics.median(ratios):.3f} |")
    return out


def silo_rows(tmp: Path) -> list[str]:
    out = tmp / "bidisperse-silo.h5"
    run("bidisperse-silo.toml", out, 1)
    res = analyse_file(out).result
    s, b = res["silo"], res["summary"]
    with RunFile(out) as f:
        d, m = f.diameters(), f.masses()
        gamma = f.group_attrs(layout.RESTITUTION).get("gamma")
    drift = (b.get("budget") or {}).get("relative_drift")
    rows = [f"| grains | {len(d)}: {int((d == d.min()).sum())} of d = {d.min():.4g}σ, "
            f"{int((d == d.max()).sum())} of d = {d.max():.4g}σ; masses {m.min():g} and {m.max():g} |",
            f"| mean diameter ⟨d⟩ | {d.mean():.4g}σ |",
            f"| aperture | {s['aperture']:g} ⟨d⟩ = {s['aperture'] * d.mean():.4g}σ |",
            f"| γ for e = 0.9 | {gamma:.7g} |",
            f"| flow rate W (grains/τ) | {s['flow_rate']:.4g} ± {s['flow_rate_err']:.2g} "
            f"(fit window {s['t_from']:.3g} … {s['t_to']:.3g} τ, R² {s['r2']:.4f}) |",
            f"| grains drained | {s['drained']} |"]
    if drift is not None:
        rows.append(f"| energy budget, relative drift | {drift:.2g} |")
    notes = [n for n in res["notes"] if "⟨d⟩" in n]
    if notes:
        rows.append(f"| analysis note | {notes[0]} |")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds of each cooling scene")
    ap.add_argument("--docs", metavar="FILE", help="also write the tables to FILE")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d, Recorder(args.docs):
        tmp = Path(d)
        print("Cooling: Haff's τ fitted to the run's T (±: the fit's standard error) and the "
              "kinetic theory's τ at the start and fitted to its T(t) over the same window.\n")
        print("| scene | seed | N | sizes | area fraction | γ | fitted τ | R² (log T) | theory τ "
              "at T0 | theory τ, same fit | fitted / theory |\n|---|---|---|---|---|---|---|---|"
              "---|---|---|")
        for config in ("cooling.toml", "bidisperse-cooling.toml"):
            for row in cooling_rows(config, args.seeds, tmp):
                print(row, flush=True)
        print("\nThe bidisperse silo (`configs/bidisperse-silo.toml`, seed 1):\n")
        print("| | |\n|---|---|")
        for row in silo_rows(tmp):
            print(row, flush=True)


if __name__ == "__main__":
    main()
