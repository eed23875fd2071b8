"""How a run ended: its status, the summary the file stores, the message and exit code."""

from __future__ import annotations

import signal
from dataclasses import dataclass, field


from granmd.engine import Status
from granmd.io import layout
from granmd.run.schedule import format_duration
from granmd.run.signals import SIGNAL_EXIT

@dataclass
class RunResult:
    status: str
    summary: dict
    exit_code: int = 0
    message: str = ""
    wall_seconds: float = 0.0
    stepping_seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def ending(status: Status, stop) -> str:
    """The file's status for the kernel's last ``status`` and the loop's early ``stop``."""
    if status.is_fault:
        return "fault"
    if status == Status.STOP_TEMPERATURE:
        return "stopped"
    if stop is not None:
        return "paused"
    return "complete"


def summary_of(sim, status: str) -> dict:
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
    if sim.initial.relaxation is not None:
        out.update(sim.initial.relaxation.summary())
    for o in sim.observables():
        if o.source == "external_potential":
            out["final_" + o.name] = e[o.name]
    return out


def last_recorded(file) -> dict:
    """The final_* of a summary as of the file's last observation row (after a fault: the last
    state that passed the guards), with its step and time."""
    obs = file[layout.OBSERVABLES]
    out = {"final_step": int(obs["total_energy/step"][-1]),
           "final_time": float(obs["total_energy/time"][-1])}
    for name in ("temperature", "kinetic_energy", "potential_energy", "total_energy",
                 "gravitational_energy"):
        if name in obs:
            out["final_" + name] = float(obs[name + "/value"][-1])
    return out


def fault_message(sim, status: Status, summary: dict) -> str:
    i = sim.counter("fault_particle")
    who = f", grain {i}" if i >= 0 else ""
    return (f"run stopped at step {sim.step}, t = {sim.time:.6g}{who}: "
            f"{status.description}; the file keeps every state before it "
            f"(last observation at step {summary['final_step']}); {status.advice}")


#: Exit code of a run that the wall-time limit paused before it made a single step.
NO_PROGRESS_EXIT = 5


def pause(sim, total: int, stop, max_wall: float | None, resume_hint: str,
          startup: float | None = None) -> tuple[int, str]:
    """The exit code and message of a run of ``total`` steps paused by ``stop`` (a signal
    number or ``"max_wall"``). ``startup``: the seconds the run took to start, given when the
    wall-time limit paused it before it made a single step — exit :data:`NO_PROGRESS_EXIT`,
    so that a loop calling it again and again does not go on unnoticed."""
    code = 0
    if stop == "max_wall":
        why = f"before the wall-time limit of {format_duration(max_wall)}"
        if startup is not None:
            return NO_PROGRESS_EXIT, (
                f"paused at step {sim.step} of {total} {why} without making a step: start-up "
                f"took {startup:.3g} s of it; give --max-wall (run.max_wall) more than the "
                f"start-up, or the run never advances; continue with: {resume_hint}")
    else:
        why = f"by {signal.Signals(stop).name}"
        code = SIGNAL_EXIT[stop]
    return code, (f"paused at step {sim.step} of {total} (t = {sim.time:.6g}) "
                  f"{why}, checkpoint written; continue with: {resume_hint}")
