"""Run every hard case of issue 6 (the slow ones too) and print a markdown table.

    python scripts/hard_cases.py            # every case at full length (several minutes)
    python scripts/hard_cases.py --quick    # the short lengths the default pytest run uses
    python scripts/hard_cases.py --docs docs/generated/hard_cases.md   # also for the manual

The cases are the functions of ``tests/hard/cases.py`` — the same runs the tests assert on. The
table has: case, what granmd does, energy error (γ = 0: max |E − E0|/E0; otherwise the energy
budget's largest deviation, see ``cases``), wall time. Then the cost of the adaptive step on the
default scene against the fixed step. Exit code 1 when a case did something the suite would
reject (the table still prints), so a nightly job notices.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from docs_output import Recorder  # noqa: E402
from hard import cases  # noqa: E402

from granmd.engine import Status  # noqa: E402
from granmd.simulation import Simulation  # noqa: E402


def _status(code) -> str:
    return Status(int(code)).description if isinstance(code, (int, np.integer)) else code


def _quote(message: str, limit: int = 240) -> str:
    text = message.replace("|", "\\|")
    return "“" + (text if len(text) <= limit else text[:limit - 1] + "…") + "”"


def _sci(x: float) -> str:
    return f"{x:.1e}"


def run_cases(quick: bool, workdir: str) -> list[tuple[cases.Outcome, str, bool]]:
    """(outcome, what granmd does, acceptable) for every case."""
    rows: list[tuple[cases.Outcome, str, bool]] = []

    def add(outcome, what, ok):
        rows.append((outcome, what, bool(ok)))
        err = "—" if outcome.energy_error is None else _sci(outcome.energy_error)
        print(f"  {outcome.case}: {err}, {outcome.wall:.1f} s", file=sys.stderr, flush=True)

    o = cases.head_on(adaptive=True)
    d = o.data
    add(o, f"completes; {d['slowed']} of {d['steps']} steps shortened, shortest "
           f"{d['dts'].min():.1e}; velocities exchanged; {_sci(d['after_error'])} left after the "
           f"collision", d["status"] == 0 and o.energy_error < 1e-3)
    t0 = time.perf_counter()
    try:
        cases.head_on(adaptive=False)
        refusal = None
    except cases.GranmdError as err:
        refusal = str(err)
    o = cases.Outcome("head-on pair, KE 1000 each, γ = 0, fixed dt = 0.001",
                      wall=time.perf_counter() - t0)
    if refusal:
        named = float(refusal.rsplit("dynamics.dt ≤ ", 1)[1])
        at = cases.head_on(adaptive=False, dt=named)
        add(o, f"refused before the run: {_quote(refusal)}; at the named dt it runs with "
               f"{_sci(at.data['after_error'])} left after the collision",
            at.data["status"] == 0 and at.data["after_error"] < 1e-4)
    else:
        add(o, "**completes without a refusal** (bug)", False)
    o = cases.head_on(adaptive=False, dt=1e-4)
    add(o, "completes; a fixed step resolving the core (ω·dt ≈ 0.13) is accurate", o.energy_error < 1e-3)

    o = cases.dense_start(steps=2_000 if quick else 10_000)
    d = o.data
    add(o, f"{d['placement']} start (area fraction {d['area_fraction']:.3f}; note: “{d['note']}”); "
           f"{d['steps']} steps, no fault; closest pair {d['closest']:.3f}σ",
        d["status"] == 0 and d["placement"] == "lattice" and d["closest"] > 0.8)

    steps = 2_000 if quick else 100_000
    o = cases.big_dense(steps, every=max(steps // 10, 1))
    d = o.data
    add(o, f"{d['placement']} start; {d['steps']} steps, {_status(d['status'])}; E ≤ E(0)·(1 + "
           f"{_sci(max(d['e_max'] / d['e0'] - 1, 0.0))}); neighbour list complete at {d['checks']} "
           f"checks ({d['missed']} missed)",
        d["status"] == 0 and d["missed"] == 0 and o.energy_error < 1e-3)

    o = cases.large_damping(steps=5_000)
    d = o.data
    add(o, f"refused: {_quote(d['refusal'].split(': ', 1)[1])}; "
           f"the named dt is {'accepted' if d['named_accepted'] else '**itself refused** (bug)'}; "
           f"at dt = 1/(6γ) on the 0.8 lattice stable, energy monotone; forced γ·dt = 1 → "
           f"{_status(d['forced_status'])} stop at step {d['forced_step']}",
        d["refusal"] and d["status"] == 0 and d["forced_status"] == Status.FAULT_KE_JUMP)

    steps = 20_000 if quick else 100_000
    for aperture, lx in ((1.0, 20.0), (20.0, 40.0)):
        o = cases.silo(aperture, steps, lx)
        d = o.data
        ok = (d["status"] == 0 and d["outside"] == 0 and d["overlaps"] == 0 and d["mismatch"] == 0
              and d["refed"] == d["exited"] and d["count_is_minus_exited"])
        add(o, f"no grain lost; {d['exited']} exits ({d['exited_second_half']} in the second "
               f"half), each re-fed ≥ r_c from the rest (closest {d['closest_refeed']:.3f}σ); "
               f"re-feeds seen in every frame = growth of exited", ok)

    o = cases.kicks(workdir, adaptive=False, steps=20_000)
    d = o.data
    if d["status"] == "refused":
        add(o, f"refused before the run, exit {d['exit_code']}, no file: {_quote(d['message'])}",
            d["exit_code"] == 2 and not d["file_left"])
    else:
        what = (f"guard stop, exit {d['exit_code']}: {_quote(d['message'])}"
                if d["status"] == "fault" else f"completes ({d['steps']} steps)")
        add(o, what + "; file finite",
            d["non_finite"] == [] and d["status"] in ("fault", "complete"))
    o = cases.kicks(workdir, adaptive=True, steps=20_000)
    d = o.data
    add(o, f"completes; {d['counters'].get('slowed_steps', 0)} of {d['steps']} steps shortened "
           f"(t = {d['time']:.3g} τ after {d['steps']} steps), T = {d['temperature']:.3g}",
        d["status"] == "complete" and o.energy_error < 1e-3)

    o = cases.overlapping_file(workdir, 0.5)
    d = o.data
    add(o, f"refused, exit {d['exit_code']}, no output file: "
           f"{_quote(d['stderr_lines'][0].split('start_0.5.h5')[-1].lstrip(chr(39) + ': '))}",
        d["exit_code"] == 2 and not d["output_exists"])
    o = cases.overlapping_file(workdir, 0.85)
    add(o, "accepted; runs, the pair flies apart; file finite",
        o.data["exit_code"] == 0 and o.data["non_finite"] == [])

    o = cases.coincident_large(workdir)
    d = o.data
    bad = d.get("non_finite", [])
    add(o, f"not refused (exit {d['exit_code']}); the file holds non-finite values in {len(bad)} "
           f"arrays ({', '.join(sorted(bad)[:3])}, …) — **bug**: no overlap check above N = 20 000"
        if bad else f"exit {d['exit_code']}; file finite",
        d["exit_code"] == 2 or not bad)

    steps = 50_000 if quick else 1_000_000
    o = cases.default_long(steps)
    d = o.data
    add(o, f"{_status(d['status'])}; E ≤ E(0)·(1 + {_sci(d['e_max'] / d['e0'] - 1)}); "
           f"{d['missed']} missed pairs in {d['checks']} list checks; forces = list-free to "
           f"{_sci(d['force_dev'])}; T → {d['t_final']:.3g}",
        d["status"] == 0 and d["missed"] == 0 and d["finite"] and o.energy_error < 1e-3)
    o = cases.default_long(3_000, every=1, overrides=(
        "kicks.enabled=true", "kicks.desired_ke=100", "dynamics.damping=0",
        "neighbors.radius_factor=1.05", "neighbors.interval=1000000",
        "guards.collision_resolution=0"))
    o.case = "stale list: skin 0.05 r_c, no scheduled rebuild, kicks at 100, 3e3 steps"
    d = o.data
    add(o, f"{d['missed']} missed pairs in {d['checks']} checks (every step)", d["missed"] == 0)

    o = cases.explode(workdir, refuse=True)
    d = o.data
    add(o, f"refused before the run, exit {d['exit_code']}, no file: "
           f"{_quote(d['stderr_lines'][0].removeprefix('granmd: error: '))}",
        d["exit_code"] == 2 and not os.path.exists(d["out"]))
    for extra in ((), ("output.observables_every=100",),
                  ("guards.ke_jump_factor=0", "output.observables_every=100")):
        o = cases.explode(workdir, extra)
        o.case += " (resolution check off)"
        d = o.data
        add(o, f"exit {d['exit_code']}, status {d['status']}: {_quote(d['fault'])}; "
               f"{len(d['non_finite'])} non-finite of {d['checked']} float arrays; frames kept: "
               f"steps {d['frame_steps'].tolist()}; summary's final T = "
               f"{d['summary']['final_temperature']:.4g} (step {d['summary'].get('final_step')})",
            d["exit_code"] == 3 and d["non_finite"] == [] and d["status"] == "fault")
    return rows


COST_SCENES = (("default (γ = 100)", ()), ("elastic (γ = 0)", ("dynamics.damping=0",)),
               ("kicks at desired_ke 5", ("kicks.enabled=true",)))


def _timed_run(overrides, steps: int) -> dict:
    sc = cases.scene("output.steps_per_display=1000000", "output.observables_every=10", *overrides)
    sim = Simulation(sc, threads=1)
    sim.start()  # compiles or loads the kernel; not timed
    tally = cases.Tally()
    t0 = time.perf_counter()
    sim.run_until(steps, lambda batch: tally.add(cases.wide(sim, batch.rows)))
    wall = time.perf_counter() - t0
    slowed = sim.counter("slowed_steps") if sc.dynamics.adaptive else 0
    return {"wall": wall, "time": sim.time, "slowed": slowed, "error": tally.budget_error}


def adaptive_cost(steps: int, repeats: int = 3) -> list[dict]:
    """Each cost scene with the fixed and the adaptive step: kernel time per step (the least of
    ``repeats`` interleaved runs: the machine is shared), the steps the rule shortened, the
    simulated time reached, wall time per τ and the energy-budget error."""
    out = []
    for label, extra in COST_SCENES:
        for mode, more in (("fixed", ()), ("adaptive", ("dynamics.adaptive=true",))):
            runs = [_timed_run(extra + more, steps) for _ in range(repeats)]
            best = min(runs, key=lambda r: r["wall"])
            out.append({"scene": label, "mode": mode, "steps": steps, **best,
                        "us_per_step": 1e6 * best["wall"] / steps,
                        "wall_per_tau": best["wall"] / best["time"]})
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the short lengths of the default pytest run")
    ap.add_argument("--docs", metavar="FILE",
                    help="also write the tables to FILE (Markdown, under a line naming the "
                         "command, date, commit and machine), e.g. docs/generated/hard_cases.md")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as workdir:
        rows = run_cases(args.quick, workdir)
    cost = adaptive_cost(20_000 if args.quick else 200_000)
    with Recorder(args.docs, [sys.argv[0], *(sys.argv[1:] if argv is None else argv)]):
        print_tables(rows, cost, t0)
    return 0 if all(ok for _, _, ok in rows) else 1


def print_tables(rows, cost, t0) -> None:
    """The table of the cases and the adaptive step's cost, as Markdown."""
    print("| case | what granmd does | energy error | wall |")
    print("|---|---|---|---|")
    for o, what, ok in rows:
        err = "—" if o.energy_error is None else _sci(o.energy_error)
        flag = "" if ok else " **(unexpected)**"
        print(f"| {o.case} | {what}{flag} | {err} | {o.wall:.1f} s |")
    print()
    print("Adaptive step against the fixed step (N = 64, dt = 0.001, serial kernel, least of 3 runs):")
    print()
    print("| scene | step | µs/step | steps shortened | simulated time | wall per τ | energy error |")
    print("|---|---|---|---|---|---|---|")
    for c in cost:
        print(f"| {c['scene']} | {c['mode']} | {c['us_per_step']:.2f} | "
              f"{100 * c['slowed'] / c['steps']:.1f} % | {c['time']:.4g} τ | "
              f"{c['wall_per_tau']:.3g} s | {_sci(c['error'])} |")
    print()
    print(f"total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    sys.exit(main())
