"""Clogging measurements for the manual (docs/clogging.md).

    python scripts/clogging.py gaps [--docs docs/generated/clog_gaps.md]
    python scripts/clogging.py sweep DIR [--docs docs/generated/clogging_sweep.md]
                                         [--figure docs/img/clogging_avalanches.png]
    python scripts/clogging.py silo [--docs docs/generated/clogging_silo.md]
                                    [--figure docs/img/clogging_silo.png]

``gaps`` runs flowing silos (no clog expected; ``granmd run`` in a temporary directory) and
tabulates the gaps between their exits; from them it chooses the clog time by the rule printed
with the table, and says whether that is granmd's default (``DEFAULT_CLOG_TIME``). The runs:
the scene of configs/clogging-sweep.toml (frictional grains of two sizes) at apertures 4, 4.5
and 5 ⟨d⟩ for 1000 τ without unclogging, and the seed's frictionless silo (300 grains in
20σ × 30σ) at 2, 3 and 4 grain diameters for 200 τ.

``sweep DIR`` reads a finished ``granmd sweep configs/clogging-sweep.toml --out DIR``: each
point's clogging statistics (``granmd analyze``'s own analysis at the default clog time), the
sweep's ⟨s⟩ table and its fit ⟨s⟩ = A(D_c − D)^(−γ) (DIR/clogging.json), and draws the
avalanche-size distributions and ⟨s⟩(D).

``silo`` runs configs/silo.toml as shipped and prints ``granmd analyze --clogging``'s clogging
section of it verbatim; then the same scene at the small apertures where it clogs
(``SEED_CLOGGING``), with unclogging, tabulated; the figure shows the exits against time and the
gaps' survival with the clog time.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from docs_output import Recorder

from granmd.analysis.clogging import DEFAULT_CLOG_TIME, exit_times
from granmd.io.reader import RunFile

ROOT = Path(__file__).resolve().parent.parent
SWEEP = ROOT / "configs" / "clogging-sweep.toml"
#: The rule's bound: a flowing gap as long as the clog time must be rarer than this per gap.
RARE = 1e-3
#: A gap's exponential tail is fitted beyond this quantile of the gaps.
TAIL_QUANTILE = 0.9
CANDIDATES = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
SILO = ROOT / "configs" / "silo.toml"
#: configs/silo.toml made to clog: apertures (grain diameters) and the overrides of every run —
#: 300 τ, blasts after 5 τ (the clog time) of 50 ε (the seed's γ = 100 damps the default 2 ε
#: blast before it breaks an arch).
SEED_CLOGGING = (1.6, 1.8, 2.0)
SEED_UNCLOG = ("run.steps=300000", "silo.unclog=true", "silo.unclog_after=5.0",
               "silo.unclog_energy=50.0")


def _run(base: Path, out: Path, overrides: list[str]) -> None:
    cmd = [sys.executable, "-m", "granmd", "run", str(base), "-q", "--set", f"output.path={out}"]
    for item in overrides:
        cmd += ["--set", item]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"granmd run failed: {done.stderr.strip()}")


def flowing_runs(tmp: Path) -> list[tuple[str, float, Path]]:
    from granmd.studies.sweep import SweepFile, _toml_value

    sweep = SweepFile.load(SWEEP)
    fixed = [f"{k}={_toml_value(v)}" for k, v in sweep.fixed.items()
             if not k.startswith(("silo.unclog", "run.steps"))]
    runs = []
    for d in (4.0, 4.5, 5.0):
        out = tmp / f"friction-{d:g}.h5"
        print(f"running the clogging sweep's scene at D = {d:g} …", file=sys.stderr)
        _run(sweep.base, out, fixed + [f"silo.aperture={d}", "run.steps=1000000"])
        runs.append(("frictional 1 : 1.4 (clogging-sweep)", d, out))
    for d in (2.0, 3.0, 4.0):
        out = tmp / f"frictionless-{d:g}.h5"
        print(f"running the frictionless silo at D = {d:g} …", file=sys.stderr)
        _run(ROOT / "configs" / "silo.toml", out,
             ["system.n_particles=300", "system.lx=20.0", "system.ly=30.0",
              "system.initial_ke=0.5", f"silo.aperture={d}", "run.steps=200000",
              "output.steps_per_display=20000", "output.observables_every=100"])
        runs.append(("frictionless, one size (silo.toml)", d, out))
    return runs


def gap_row(kind: str, d: float, path: Path, skip: float = 20.0) -> dict:
    """The gaps between exits after the first ``skip`` τ (the pile settling) of one run."""
    with RunFile(path) as run:
        t, lo, hi = exit_times(run)
    t = t[t >= lo + skip]
    g = np.diff(t)
    q = float(np.quantile(g, TAIL_QUANTILE))
    lam = float((g[g >= q] - q).mean())  # exponential tail beyond q (ML decay length)
    tail = {T: (1.0 - TAIL_QUANTILE) * math.exp(-(T - q) / lam) for T in CANDIDATES}
    return {"kind": kind, "aperture": d, "exits": int(t.size), "gaps": int(g.size),
            "rate": g.size / float(g.sum()), "median": float(np.median(g)),
            "p99": float(np.quantile(g, 0.99)), "p999": float(np.quantile(g, 0.999)),
            "max": float(g.max()), "q": q, "lam": lam, "tail": tail,
            "open": float(hi - t[-1])}


def gaps(args) -> None:
    with tempfile.TemporaryDirectory() as d, Recorder(args.docs):
        rows = [gap_row(kind, a, path) for kind, a, path in flowing_runs(Path(d))]
        print("| scene | D | exits | W (1/τ) | median gap (τ) | 99 % | 99.9 % | longest | "
              f"tail λ_g (τ) | P(gap ≥ 3τ) | P(gap ≥ 5τ) | end: no exit for (τ) |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['kind']} | {r['aperture']:g} | {r['exits']} | {r['rate']:.3g} | "
                  f"{r['median']:.3g} | {r['p99']:.3g} | {r['p999']:.3g} | {r['max']:.3g} | "
                  f"{r['lam']:.3g} | {r['tail'][3.0]:.1e} | {r['tail'][5.0]:.1e} | "
                  f"{r['open']:.3g} |")
        chosen = next((T for T in CANDIDATES
                       if all(r["max"] < T and r["tail"][T] < RARE for r in rows)), None)
        print()
        print(f"Gaps after the first 20 τ; the tail λ_g is the mean excess of the gaps beyond "
              f"their {TAIL_QUANTILE:.0%} quantile q (the maximum-likelihood decay length of an "
              f"exponential tail) and P(gap ≥ T) = {1 - TAIL_QUANTILE:.1f}·exp(−(T − q)/λ_g) its "
              f"extrapolation. Rule: the clog time is the shortest of "
              f"{', '.join(f'{T:g}' for T in CANDIDATES)} τ that is longer than every gap "
              f"measured in these flowing runs and that a flowing gap reaches with a probability "
              f"below {RARE:g} per gap in every one of them: **{chosen:g} τ**"
              + (" (granmd's default, `DEFAULT_CLOG_TIME`)." if chosen == DEFAULT_CLOG_TIME
                 else f" — granmd's default is {DEFAULT_CLOG_TIME:g} τ: update it."))


def sweep(args) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from granmd.analysis.clogging import CriticalApertureFit
    from granmd.analysis.report import analyse_file

    out = Path(args.dir)
    (group,) = json.loads((out / "clogging.json").read_text(encoding="utf-8"))
    fit = group["critical_aperture"]
    def aperture(path):
        with RunFile(path) as run:
            return run.aperture

    files = sorted(out.glob("*.h5"), key=aperture)
    with Recorder(args.docs):
        print("| D (⟨d⟩) | run (τ) | exits | clogs | blasts | complete avalanches | ⟨s⟩ | "
              "tail λ (s ≥ s_min) | p = 1 − e^(−1/λ) | median clog (τ) | W in avalanches "
              "(1/τ) |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        analyses = []
        for path in files:
            a = analyse_file(path)
            analyses.append(a)
            r, c = a.result, a.result["clogging"]
            tail = c["tail"]
            lam = ("—" if tail["decay_length"] is None else
                   f"{tail['decay_length']:.3g} ± {tail['decay_length_err']:.2g} "
                   f"(s ≥ {tail['from']}, {tail['samples']})")
            p = "—" if tail["p_clog"] is None else f"{tail['p_clog']:.3g}"
            mean = ("—" if c["mean_size"] is None else f"{c['mean_size']:.4g}"
                    + (f" ± {c['mean_size_err']:.2g}" if c["mean_size_err"] is not None else ""))
            med = c["clog_duration"]["median"]
            print(f"| {r['silo']['aperture']:g} | {r['summary']['time']:.0f} | {c['exits']} | "
                  f"{c['clogs']} | {c['blasts']['blasts']} | {c['avalanches']} | {mean} | {lam} "
                  f"| {p} | {'—' if med is None else f'{med:.3g}'} | "
                  f"{c['flow_rate']:.3g} ± {c['flow_rate_err']:.2g} |")
        exp_fit = exponential_growth(fit["table"])
        print()
        if fit["d_c"] is None:
            print("The fit ⟨s⟩ = A(D_c − D)^(−γ) did not converge or had too few apertures.")
        else:
            print(f"Fit ⟨s⟩ = A(D_c − D)^(−γ) over the {len(fit['table'])} apertures with "
                  f"an ⟨s⟩ (weighted by their errors): **D_c = {fit['d_c']:.3g} ± "
                  f"{fit['d_c_err']:.2g} ⟨d⟩, γ = {fit['gamma']:.3g} ± {fit['gamma_err']:.2g}**, "
                  f"A = {fit['A']:.3g} ± {fit['A_err']:.2g}, R² of ln⟨s⟩ = {fit['r2']:.4f}; "
                  f"χ²/dof = {chi2(fit['table'], power=fit):.3g}. D_c "
                  + ("is resolved." if fit["resolved"] else
                     "is **not resolved**: its error exceeds its distance beyond the largest "
                     "aperture."))
        if exp_fit is not None:
            print()
            print(f"For comparison, exponential growth ⟨s⟩ = B·exp(D/D_0) (a straight line in "
                  f"ln⟨s⟩, the same weights; no critical aperture): D_0 = {exp_fit[1]:.3g} ± "
                  f"{exp_fit[2]:.2g} ⟨d⟩, χ²/dof = {exp_fit[3]:.3g}.")
    if args.figure:
        fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
        colours = plt.cm.viridis(np.linspace(0, 0.9, len(analyses)))
        for a, colour in zip(analyses, colours):
            clog = a.clogging
            size, _, survival = clog.distribution()
            if not size.size:
                continue
            d = a.result["silo"]["aperture"]
            left.step(size, survival, where="post", color=colour,
                      label=f"D = {d:g}: {clog.sizes.size} avalanches")
            if math.isfinite(clog.tail["decay_length"]):
                s = np.linspace(clog.tail["from"], size.max(), 100)
                left.plot(s, clog.tail_curve(s), "--", color=colour, lw=1)
        left.set_xscale("log")
        left.set_yscale("log")
        left.set_xlabel("avalanche size s / grains")
        left.set_ylabel("fraction of avalanches ≥ s")
        left.set_title("avalanche sizes (dashed: exponential tails)", fontsize="medium")
        left.legend(fontsize="small")
        t = [row for row in fit["table"]]
        d = np.array([row["aperture"] for row in t])
        s = np.array([row["mean_size"] for row in t])
        e = np.array([row["mean_size_err"] if row["mean_size_err"] is not None else np.nan
                      for row in t])
        right.errorbar(d, s, yerr=e, fmt="o", label=r"$\langle s\rangle$ (complete avalanches)")
        if exp_fit is not None:
            x = np.linspace(d.min() - 0.1, d.max() + 0.1, 200)
            right.plot(x, np.exp(exp_fit[0] + x / exp_fit[1]), ":", color="tab:green",
                       label=f"exp(D/D_0), D_0 = {exp_fit[1]:.3g}")
        if fit["d_c"] is not None:
            curve = CriticalApertureFit()
            curve.A, curve.d_c, curve.gamma = fit["A"], fit["d_c"], fit["gamma"]
            x = np.linspace(d.min() - 0.1, min(d.max() + 0.1, fit["d_c"] - 1e-3), 200)
            right.plot(x, curve.curve(x), color="tab:red",
                       label=f"A(D_c − D)^−γ: D_c = {fit['d_c']:.3g}, γ = {fit['gamma']:.3g}")
        right.set_yscale("log")
        right.set_xlabel("aperture D / ⟨d⟩")
        right.set_ylabel(r"mean avalanche size $\langle s\rangle$ / grains")
        right.legend(fontsize="small")
        fig.tight_layout()
        Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.figure, dpi=100)
        print(f"figure: {args.figure}", file=sys.stderr)


def _weighted(table):
    d = np.array([r["aperture"] for r in table], float)
    s = np.array([r["mean_size"] for r in table], float)
    e = np.array([np.nan if r["mean_size_err"] is None else r["mean_size_err"] for r in table])
    keep = np.isfinite(s) & np.isfinite(e) & (e > 0)
    return d[keep], np.log(s[keep]), e[keep] / s[keep]


def exponential_growth(table):
    """Weighted straight line ln⟨s⟩ = a + D/D_0: (a, D_0, D_0's error, χ²/dof), or None."""
    d, y, w = _weighted(table)
    if d.size < 3:
        return None
    coef, cov = np.polyfit(d, y, 1, w=1.0 / w, cov="unscaled")
    slope, err = coef[0], math.sqrt(cov[0, 0])
    chi = float(np.sum(((np.polyval(coef, d) - y) / w) ** 2) / (d.size - 2))
    return float(coef[1]), float(1.0 / slope), float(err / slope**2), chi


def chi2(table, power):
    """χ²/dof of the power-law fit in ln⟨s⟩ (three parameters)."""
    d, y, w = _weighted(table)
    model = np.log(power["A"]) - power["gamma"] * np.log(power["d_c"] - d)
    return float(np.sum(((model - y) / w) ** 2) / max(d.size - 3, 1))


def _section(text: str, title: str) -> str:
    """The block of ``granmd analyze``'s text output that starts with ``title``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(title))
    end = next((i for i in range(start + 1, len(lines))
                if lines[i] and not lines[i].startswith(" ")), len(lines))
    return "\n".join(lines[start:end])


def silo(args) -> None:
    from granmd.analysis.report import analyse_file

    with tempfile.TemporaryDirectory() as tmp, Recorder(args.docs):
        tmp = Path(tmp)
        shipped = tmp / "silo.h5"
        print("running configs/silo.toml …", file=sys.stderr)
        _run(SILO, shipped, [])
        done = subprocess.run([sys.executable, "-m", "granmd", "analyze", str(shipped),
                               "--clogging"], capture_output=True, text=True, check=True)
        print("`granmd run configs/silo.toml -o silo.h5` (as shipped: 64 grains, D = 5, "
              "68 τ), then `granmd analyze silo.h5 --clogging`; its silo and clogging "
              "sections:\n")
        print("```")
        print(_section(done.stdout, "silo"))
        print(_section(done.stdout, "clogging"))
        print("```\n")
        runs = [("as shipped, D = 5", 5.0, shipped)]
        for d in SEED_CLOGGING:
            out = tmp / f"silo-{d:g}.h5"
            print(f"running configs/silo.toml at D = {d:g} …", file=sys.stderr)
            _run(SILO, out, [f"silo.aperture={d}", *SEED_UNCLOG])
            runs.append((f"D = {d:g}, unclogging", d, out))
        print("The same scene at smaller apertures, each `--set silo.aperture=D "
              + " ".join(f"--set {o}" for o in SEED_UNCLOG) + "`:\n")
        print("| configs/silo.toml | D | run (τ) | exits | clogs | blasts | complete avalanches "
              "| ⟨s⟩ | median clog (τ) | W in avalanches (1/τ) | longest flowing gap (τ) |")
        print("|---|---|---|---|---|---|---|---|---|---|---|")
        analyses = []
        for label, d, path in runs:
            a = analyse_file(path)
            analyses.append((label, a))
            c = a.result["clogging"]
            mean = ("—" if c["mean_size"] is None else f"{c['mean_size']:.3g}"
                    + (f" ± {c['mean_size_err']:.2g}" if c["mean_size_err"] is not None else ""))
            med = c["clog_duration"]["median"]
            blasts = c["blasts"]["blasts"] if c["blasts"] else "off"
            print(f"| {label} | {d:g} | {a.result['summary']['time']:.0f} | {c['exits']} | "
                  f"{c['clogs']} | {blasts} | {c['avalanches']} | {mean} | "
                  f"{'—' if med is None else f'{med:.3g}'} | "
                  f"{c['flow_rate']:.3g} ± {c['flow_rate_err']:.2g} | "
                  f"{c['flowing_gaps']['max']:.3g} |")
        if args.figure:
            _silo_figure(analyses, args.figure)


def _silo_figure(analyses, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(analyses)))
    clog_time = None
    for (label, a), colour in zip(analyses, colours):
        with RunFile(a.path) as run:
            t, lo, hi = exit_times(run)
        clog_time = a.result["clogging"]["clog_time"]
        left.step(np.concatenate([[lo], t, [hi]]), np.concatenate([[0], np.arange(1, t.size + 1),
                                                                   [t.size]]),
                  where="post", color=colour, label=label)
        g = np.sort(np.diff(t))
        right.step(g, 1.0 - np.arange(g.size) / g.size, where="post", color=colour,
                   label=f"{label}: {g.size} gaps")
    left.set_xlabel("t / τ")
    left.set_ylabel("grains that left")
    left.set_title("exits (flat stretches: clogs)", fontsize="medium")
    left.legend(fontsize="small")
    right.axvline(clog_time, color="k", ls=":", label=f"clog time {clog_time:g} τ")
    right.set_xscale("log")
    right.set_yscale("log")
    right.set_xlabel("gap between exits / τ")
    right.set_ylabel("fraction of gaps ≥ this")
    right.legend(fontsize="small")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    print(f"figure: {path}", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    g = sub.add_parser("gaps", help="gaps between exits of flowing runs; the clog time")
    g.add_argument("--docs", metavar="FILE", help="also write the output to FILE (Markdown)")
    s = sub.add_parser("sweep", help="the clogging sweep's tables, fit and figure")
    s.add_argument("dir", help="the --out directory of granmd sweep configs/clogging-sweep.toml")
    s.add_argument("--docs", metavar="FILE", help="also write the output to FILE (Markdown)")
    s.add_argument("--figure", metavar="PNG", help="draw the avalanche sizes and ⟨s⟩(D) here")
    o = sub.add_parser("silo", help="configs/silo.toml's clogging output, and at small apertures")
    o.add_argument("--docs", metavar="FILE", help="also write the output to FILE (Markdown)")
    o.add_argument("--figure", metavar="PNG", help="draw the exits and the gaps here")
    args = ap.parse_args()
    {"gaps": gaps, "sweep": sweep, "silo": silo}[args.what](args)


if __name__ == "__main__":
    main()
