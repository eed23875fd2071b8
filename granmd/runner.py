"""Drive a run: scene → simulation → kernel chunks → H5MD file, with progress and a summary.

Order: everything that can be refused (output path, initial state) is checked before the output
file is created, so bad input never leaves a file behind. Then the step-0 state is written, the
kernel advances in chunks of about ``CHUNK_SECONDS`` of wall time, and after each chunk the
buffers are written, the progress is reported and the stop conditions are handled.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np

from granmd import engine, layout
from granmd.errors import GranmdError, RunFault
from granmd.simulation import Simulation, steps_per_second_guess
from granmd.writer import H5MDWriter

CHUNK_SECONDS = 0.5

FAULT_ADVICE = {
    engine.FAULT_NONFINITE: "lower dynamics.dt or turn on dynamics.adaptive",
    engine.FAULT_OUTSIDE: "lower dynamics.dt (a grain crossed the box in one step)",
    engine.FAULT_KE_JUMP: "lower dynamics.dt, turn on dynamics.adaptive, or raise "
                          "guards.ke_jump_factor if the heating is physical",
    engine.FAULT_REFEED: "the silo is full to the top; lower system.n_particles",
}


@dataclass
class RunResult:
    status: str
    summary: dict
    exit_code: int = 0
    message: str = ""
    wall_seconds: float = 0.0
    stepping_seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def check_output_path(path: str, force: bool) -> None:
    if os.path.isdir(path):
        raise GranmdError(f"output.path {path!r} is a directory")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise GranmdError(f"output.path {path!r}: directory {parent!r} does not exist")
    if os.path.exists(path) and not force:
        raise GranmdError(f"output.path {path!r} exists; use --force to overwrite it "
                          f"(or --resume to continue it)")


class Reporter:
    """Progress on a terminal (tqdm) or a status line every ``every`` seconds (cron, logs)."""

    def __init__(self, total: int, quiet: bool, tty: bool, every: float = 10.0, echo=print):
        self.total, self.quiet, self.tty, self.every, self.echo = total, quiet, tty, every, echo
        self.bar = None
        self.last = time.monotonic() - every  # the first update prints at once
        if tty and not quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="step", unit_scale=True, leave=False)

    def update(self, sim: Simulation, rate: float) -> None:
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.n = sim.step
            e = sim.energies()
            self.bar.set_postfix_str(f"t={sim.time:.4g} T={e['temperature']:.4g}", refresh=False)
            self.bar.refresh()
            return
        now = time.monotonic()
        if now - self.last >= self.every:
            self.last = now
            e = sim.energies()
            self.echo(f"step {sim.step}/{self.total} t={sim.time:.6g} T={e['temperature']:.6g} "
                      f"E={e['total_energy']:.8g} {rate:.4g} steps/s")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def summary_of(sim: Simulation, status: str) -> dict:
    s = sim.scene.system
    e = sim.energies()
    out = {
        "status": status,
        "n_particles": s.n_particles,
        "density": s.n_particles / (s.lx * s.ly),
        "area_fraction": sim.scene.area_fraction,
        "steps": sim.step,
        "time": sim.time,
        "initial_temperature": sim.initial_temperature,
        "final_temperature": e["temperature"],
        "final_kinetic_energy": e["kinetic_energy"],
        "final_potential_energy": e["potential_energy"],
        "final_total_energy": e["total_energy"],
        "placement": sim.initial.placement,
    }
    if "gravity" in {x.name for x in sim.kernel.effects}:
        g = sim.scene.silo.gravity
        out["final_gravitational_energy"] = float(g * np.sum(sim.x[:, 1]))
    return out


class Run:
    """One ``granmd run``: owns the simulation and the writer."""

    def __init__(self, scene, force: bool = False, quiet: bool = False, tty: bool = False,
                 echo=print, status_every: float = 10.0):
        self.scene = scene
        self.path = scene.output.path
        self.quiet, self.tty, self.echo = quiet, tty, echo
        self.status_every = status_every
        check_output_path(self.path, force)
        self.sim = Simulation(scene)  # may refuse the initial state: no file yet
        self.writer: H5MDWriter | None = None
        self.force = force

    def _open_writer(self) -> None:
        if os.path.exists(self.path):
            os.remove(self.path)  # --force was given (checked in __init__)
        sim = self.sim
        self.writer = H5MDWriter(self.path, self.scene, sim.observable_names(),
                                 self.scene.silo.enabled, sim.n, sim.hist_edges, sim.speed_edges)

    def _drain(self, final: bool = False) -> None:
        sim, w = self.sim, self.writer
        rows = sim.take_observables()
        if len(rows):
            cols = {name: rows[:, i] for i, name in enumerate(engine.OBS_COLUMNS)}
            w.append_observables(cols, rows[:, 0].astype(np.int64), rows[:, 1])
        step, t, x, v = sim.take_frames()
        if len(step):
            w.append_frames(step, t, x, v)
        ev = sim.take_events()
        if len(ev):
            w.append_events(ev)
        if final or w.frames_since_flush >= self.scene.output.flush_every:
            self._write_state("running" if not final else None)
            w.flush()

    def _write_state(self, status: str | None) -> None:
        sim = self.sim
        summary = summary_of(sim, status or "running")
        self.writer.write_histograms(sim.hist)
        self.writer.write_state(summary, sim.neighbor_builds(), sim.counters())

    def execute(self) -> RunResult:
        sim = self.sim
        t_wall = time.monotonic()
        if not self.quiet:
            from granmd.restitution import describe

            self.echo(describe(self.scene))
            if sim.initial.note:
                self.echo(f"initial state: {sim.initial.note}")
        self._open_writer()
        total = self.scene.run.steps
        reporter = Reporter(total, self.quiet, self.tty, self.status_every, self.echo)
        try:
            sim.start()
            self._drain()
            status, stepping = self._loop(total, reporter)
        finally:
            reporter.close()
        return self._finish(status, stepping, time.monotonic() - t_wall)

    def _loop(self, total: int, reporter: Reporter):
        sim = self.sim
        rate = steps_per_second_guess(sim.n)
        stepping = 0.0
        status = engine.END
        while sim.step < total:
            target = min(total, sim.step + max(1, int(rate * CHUNK_SECONDS)))
            t0 = time.perf_counter()
            start = sim.step
            status = sim.advance(target)
            dt = time.perf_counter() - t0
            stepping += dt
            if sim.step > start and dt > 0:
                rate = 0.5 * rate + 0.5 * (sim.step - start) / dt
            self._drain()
            reporter.update(sim, rate)
            if status == engine.STOP_TEMPERATURE or status >= engine.FAULT_NONFINITE:
                break
        return status, stepping

    def _finish(self, status: int, stepping: float, wall: float) -> RunResult:
        sim = self.sim
        if status >= engine.FAULT_NONFINITE:
            name = "fault"
        elif status == engine.STOP_TEMPERATURE:
            name = "stopped"
        else:
            name = "complete"
        self._drain(final=True)
        self._write_state(name)
        summary = summary_of(sim, name)
        message = ""
        code = 0
        if name == "fault":
            i = sim.counter("fault_particle")
            who = f", grain {i}" if i >= 0 else ""
            message = (f"run stopped at step {sim.step}, t = {sim.time:.6g}{who}: "
                       f"{engine.STATUS_NAMES[status]}; the file keeps every state before it; "
                       f"{FAULT_ADVICE[status]}")
            self.writer.file[layout.SUMMARY].attrs["fault"] = message
            code = RunFault.exit_code
        self.writer.close()
        return RunResult(name, summary, code, message, wall, stepping,
                         {"counters": sim.counters(), "builds": sim.neighbor_builds(),
                          "memory_bytes": sim.memory_bytes()})


def format_summary(result: RunResult, path: str) -> str:
    s = result.summary
    lines = [
        f"status      {result.status}",
        f"file        {path}",
        f"particles   {s['n_particles']}  density N/(Lx·Ly) = {s['density']:.6g}  "
        f"area fraction = {s['area_fraction']:.4f}",
        f"steps       {s['steps']}  time = {s['time']:.6g}",
        f"final T     {s['final_temperature']:.8g}  (initial {s['initial_temperature']:.8g})",
        f"final E     {s['final_total_energy']:.10g}  (kinetic {s['final_kinetic_energy']:.8g}, "
        f"pair {s['final_potential_energy']:.8g})",
    ]
    b = result.extra.get("builds", {})
    lines.append(f"neighbours  {b.get('builds_interval', 0)} scheduled, "
                 f"{b.get('builds_displacement', 0)} by displacement, "
                 f"{b.get('builds_forced', 0)} after re-feeds")
    counters = {k: v for k, v in result.extra.get("counters", {}).items()}
    if counters:
        lines.append("counters    " + ", ".join(f"{k} = {v}" for k, v in counters.items()))
    if result.stepping_seconds > 0 and s["steps"] > 0:
        ns = 1e9 * result.stepping_seconds / (s["steps"] * s["n_particles"])
        lines.append(f"speed       {s['steps'] / result.stepping_seconds:.4g} steps/s, "
                     f"{ns:.3g} ns/particle-step; stepping {result.stepping_seconds:.3g} s of "
                     f"{result.wall_seconds:.3g} s wall")
    return "\n".join(lines)


__all__ = ["Run", "RunResult", "format_summary", "check_output_path"]
