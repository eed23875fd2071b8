"""The manual's tables and figures of the hopper and obstacle sweeps, from the sweeps' files,
through the analysis ``granmd analyze`` runs on several [hopper] files (granmd/analysis/hopper.py).

    python scripts/hopper_tables.py hopper DIR [--docs FILE.md] [--figure FILE.png]
    python scripts/hopper_tables.py obstacle DIR [--docs FILE.md] [--figure FILE.png]

``hopper``: W(D) per half-angle with the Beverloo fits (configs/hopper-sweep.toml's points);
``obstacle``: ⟨s⟩ per outlet, without and with the obstacle at each height
(configs/obstacle-sweep.toml's). The tables are printed as Markdown (and, with ``--docs``,
written under a line naming the command, date, commit and machine: scripts/docs_output.py).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from docs_output import Recorder


def _num(value, err=None, digits=4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    text = f"{value:.{digits}g}"
    if err is not None and isinstance(err, float) and math.isfinite(err):
        text += f" ± {err:.2g}"
    return text


def study_of(directory: Path):
    from granmd.analysis.batch import analyse_files

    files = sorted(str(p) for p in Path(directory).glob("*.h5"))
    if len(files) < 2:
        raise SystemExit(f"hopper_tables: {directory}: fewer than two .h5 files")
    batch = analyse_files(files, clogging=True)
    if batch.hopper is None:
        raise SystemExit(f"hopper_tables: {directory}: not all files are [hopper] scenes")
    return batch


def hopper_table(study) -> None:
    print("| θ (°) | D (⟨d⟩) | files | W (grains/τ) |")
    print("|---|---|---|---|")
    for angle, rows in study.flow.table.items():
        for d, n, w, e in rows:
            print(f"| {angle:g} | {d:g} | {n} | {_num(w, e)} |")
    print()
    print("| θ (°) | C (3/2 fit) | k (⟨d⟩) | R² | β (free) | k (free) |")
    print("|---|---|---|---|---|---|")
    for angle, fit in study.flow.fits.items():
        print(f"| {angle:g} | {_num(fit.C, fit.C_err)} | {_num(fit.k, fit.k_err)} | "
              f"{_num(fit.r2, digits=5)} | {_num(fit.beta, fit.beta_err)} | "
              f"{_num(fit.free_k, fit.free_k_err)} |")


def obstacle_table(batch) -> None:
    study = batch.hopper
    clogs = {}
    for f in study.files:
        c = f.analysis.result.get("clogging") or {}
        blasts = (c.get("blasts") or {}).get("blasts")
        key = (f.outlet, f.obstacle)
        old = clogs.get(key, (0, 0, 0))
        clogs[key] = (old[0] + int(c.get("exits") or 0), old[1] + int(c.get("clogs") or 0),
                      old[2] + int(blasts or 0))
    print("| D (⟨d⟩) | obstacle: h (⟨d⟩), R (⟨d⟩) | exits | clogs | blasts | avalanches | "
          "⟨s⟩ | ⟨s⟩ / ⟨s⟩ without |")
    print("|---|---|---|---|---|---|---|---|")
    for d, rows in study.clogging.table.items():
        none = next((r for r in rows if r[0] is None), None)
        for ob, _, n, m, e in rows:
            exits, nclogs, blasts = clogs[(d, ob)]
            what = "none" if ob is None else f"{ob[0]:g}, {ob[1]:g}"
            ratio = "—"
            if ob is not None and none is not None and math.isfinite(none[3]) and n:
                r = m / none[3]
                rel = math.hypot(e / m if m else math.nan, none[4] / none[3])
                ratio = _num(r, r * rel, 3)
            print(f"| {d:g} | {what} | {exits} | {nclogs} | {blasts} | {n} | {_num(m, e)} | "
                  f"{ratio} |")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("what", choices=("hopper", "obstacle"))
    p.add_argument("directory", type=Path)
    p.add_argument("--docs", default=None)
    p.add_argument("--figure", default=None)
    a = p.parse_args(argv)
    batch = study_of(a.directory)
    with Recorder(a.docs):
        if a.what == "hopper":
            hopper_table(batch.hopper)
        else:
            obstacle_table(batch)
    if a.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.4, 4.8))
        (batch.hopper.flow if a.what == "hopper" else batch.hopper.clogging).plot(ax)
        fig.savefig(a.figure, dpi=110, bbox_inches="tight")
        print(f"figure: {a.figure}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
