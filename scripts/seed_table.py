"""The analysed numbers of the seed scenes (the table of docs/analysis.md): each scene run by
``granmd run`` as the page's commands run it, in a temporary directory, and read back by
``granmd analyze``'s own analysis (``granmd.analysis.report.analyse_file``).

    python scripts/seed_table.py                                   # print the table
    python scripts/seed_table.py --docs docs/generated/seed_scenes.md
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from docs_output import Recorder

from granmd.analysis.report import analyse_file

ROOT = Path(__file__).resolve().parent.parent

#: (label, scene, its --set overrides, analyse from t): the commands of docs/analysis.md.
SCENES = [
    ("kicks (t ≥ 10)", "kicks.toml", ["run.steps=68000", "output.steps_per_display=100",
                                      "output.observables_every=10"], 10.0),
    ("silo, D = 5", "silo.toml", ["run.steps=40000", "output.steps_per_display=200",
                                  "output.observables_every=10"], None),
    ("default, cooling to 10 %", "default.toml", ["run.steps=20000", "output.steps_per_display=100",
                                                  "run.stop_temperature_fraction=0.1"], None),
    ("`configs/cooling.toml`", "cooling.toml", [], None),
]


def run(config: str, sets: list[str], out: Path) -> None:
    args = [sys.executable, "-m", "granmd", "run", str(ROOT / "configs" / config), "-q",
            "-o", str(out)] + [a for s in sets for a in ("--set", s)]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"{config}: granmd run failed: {done.stderr.strip()}")


def _g(x, digits=4) -> str:
    return "—" if x is None else f"{x:.{digits}g}"


def cooling_cell(res: dict) -> str:
    t = res["temperature"]
    driven = any("driven" in n for n in res["notes"])
    if t["haff_tau"] is None:
        return "driven" if driven else "steady"
    t50 = "not reached" if t["t_50pct"] is None else f"= {_g(t['t_50pct'])}"
    t10 = "not reached" if t["t_10pct"] is None else f"= {_g(t['t_10pct'])}"
    return (f"T {_g(t['T0'])} → {_g(t['final'])} at t = {_g(res['summary']['time'])}; "
            f"t₅₀ {t50}, t₁₀ {t10}; Haff τ = {_g(t['haff_tau'])} ± {_g(t['haff_tau_err'], 2)} "
            f"(R² {t['haff_r2']:.3f})")


def flow_cell(res: dict) -> str:
    s = res["silo"]
    if s is None:
        return "—"
    return (f"{_g(s['flow_rate'])} ± {_g(s['flow_rate_err'], 2)} grains/τ (R² {s['r2']:.3f}, "
            f"after t = {_g(s['t_from'], 3)})")


def row(label: str, res: dict) -> str:
    v = res["velocity"]
    vx, vy = v["vx"], v["vy"]
    mb = v["speed"]["maxwell_boltzmann"]["total_variation"] if v["speed"] else None
    return (f"| {label} | {_g(v['temperature'])} | {_g(vx['sigma'])} ± {_g(vx['sigma_err'], 2)} | "
            f"{_g(vx['w'])} | {vx['sigma2_over_T']:.3g}, {vy['sigma2_over_T']:.3g} | {_g(mb, 2)} | "
            f"{cooling_cell(res)} | {flow_cell(res)} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--docs", metavar="FILE", help="also write the table to FILE")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d, Recorder(args.docs):
        print("| scene | T | σ (vx) | w = 2σ | σ²/T (vx, vy) | MB distance | cooling | "
              "flow rate W |\n|---|---|---|---|---|---|---|---|")
        budgets = []
        for label, config, sets, t_from in SCENES:
            out = Path(d) / f"{Path(config).stem}.h5"
            run(config, sets, out)
            res = analyse_file(out, t_from).result
            print(row(label, res), flush=True)
            drift = (res["summary"].get("budget") or {}).get("relative_drift")
            budgets.append(f"{label}: {res['status']} at t = {_g(res['summary']['time'])}, "
                           f"energy budget relative drift {_g(drift, 2)}")
        print("\n" + "; ".join(budgets) + ".")


if __name__ == "__main__":
    main()
