"""A simulation: the scene's kernel plus every array of its state, advanced chunk by chunk.

The kernel owns the step loop; this object allocates the arrays, starts the state, asks the
kernel to advance, and drains the buffers (observables, frames, event log) the kernel fills.
Everything a step needs from one step to the next lives in these arrays, so saving them is a
complete checkpoint.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from granmd import engine, resolution, rng
from granmd.engine.neighbors import initial_capacity
from granmd.scene import engine_numbers, histogram_bins, initial_state

#: Target size of the frame buffer; frames are copied out of the kernel when it fills.
FRAME_BUFFER_BYTES = 8 << 20
#: Grains from which ``threads`` > 1 selects the parallel kernel. Measured on this 2-core
#: machine (each pair's term once in parallel, then each grain's sum): from 16 384 grains two
#: threads took 0.71-1.13× the serial time (median 0.9; 0.71 at 262 144, ρ = 0.7, γ = 100);
#: below, the parallel regions' fixed cost per step is not repaid.
PARALLEL_FROM = 16384
#: Rows of the observables buffer.
OBS_BUFFER_ROWS = 8192


class Simulation:
    """Kernel and state of one scene. ``threads`` = 1 compiles the serial kernel; more threads
    the parallel one, from PARALLEL_FROM grains on (below it the serial kernel is faster, and
    both give the same results bit for bit); ``parallel`` = True/False forces the choice."""

    def __init__(self, scene, threads: int | None = None, initial=None,
                 parallel: bool | None = None):
        self.scene = scene
        threads = scene.run.threads if threads is None else threads
        if threads == 0:
            threads = numba.config.NUMBA_NUM_THREADS
        self.threads = threads
        if parallel is None:
            parallel = threads > 1 and scene.system.n_particles >= PARALLEL_FROM
        self.kernel = engine.kernel_for(scene, parallel=parallel)
        if parallel and threads > 1:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        s = scene.system
        n = s.n_particles
        self.n = n
        self.rng = rng.new_state(scene.run.seed)
        self.initial = initial if initial is not None else initial_state(scene, self.rng)
        self.x = np.array(self.initial.x, dtype=np.float64, order="C")  # copies: the initial
        self.v = np.array(self.initial.v, dtype=np.float64, order="C")  # state stays as it was
        self.ids = np.arange(n, dtype=np.int64)  # original index of the grain in each slot
        self.f = np.zeros((n, 2))
        self.fd = np.zeros((n, 2))
        self.xb = self.x.copy()
        r_list = scene.neighbors.radius_factor * scene.cutoff
        self.nbr = np.zeros((n, initial_capacity(n, n / (s.lx * s.ly), r_list)), np.int32)
        self.nnb = np.zeros(n, np.int32)
        # derived from the rows at every build (not saved): the flat pair array, and for the
        # parallel kernel each grain's pairs and the per-pair term buffer
        self.pairs = np.zeros((0, 3), np.int32)
        self.links = np.zeros((2, n + 1), np.int64)
        self.terms = np.zeros((0, self.kernel.terms_width))
        self.sc = np.zeros((4, n))
        self.isc = np.zeros((2, n), np.int64)  # close-cutoff counts, boundary flags
        numbers = engine_numbers(scene)
        self.prm = self.kernel.pack_params(scene, numbers)
        sl = self.kernel.slots
        self.icnt = np.zeros(len(sl.counter), np.int64)
        self.facc = np.zeros(len(sl.accumulator))
        width, vmin, nbins = histogram_bins(scene)
        self.hist_edges = vmin + width * np.arange(nbins + 1)
        self.speed_edges = width * np.arange(nbins + 1)
        self.hist = np.zeros((3, nbins + 2), np.int64)
        self.events = np.zeros((max(4 * n, 1024), 3))
        self.obs = np.zeros((OBS_BUFFER_ROWS, len(engine.OBS_COLUMNS)))
        frames = int(max(1, min(scene.output.flush_every, FRAME_BUFFER_BYTES // (32 * n))))
        self.fstep = np.zeros(frames, np.int64)
        self.ftime = np.zeros(frames)
        self.fx = np.zeros((frames, n, 2))
        self.fv = np.zeros((frames, n, 2))
        self.initial_temperature = None

    # --- slots ------------------------------------------------------------------------------
    def counter(self, name: str) -> int:
        return int(self.icnt[self.kernel.slots.counter[name]])

    def accumulator(self, name: str) -> float:
        return float(self.facc[self.kernel.slots.accumulator[name]])

    def set_param(self, name: str, value: float) -> None:
        self.prm[self.kernel.slots.prm[name]] = value

    @property
    def step(self) -> int:
        return self.counter("step")

    @property
    def time(self) -> float:
        return (self.accumulator("time_ref")
                + (self.step - self.counter("time_ref_step")) * self.accumulator("dt_current"))

    # --- running ----------------------------------------------------------------------------
    def start(self) -> None:
        """Check the step resolves the scene's collisions (granmd.resolution), build the list,
        compute F(0), record the step-0 observation and frame."""
        resolution.check_resolution(self.scene, self.v)
        k = self.kernel
        self.nbr, self.pairs, self.terms = k.init(
            self.x, self.v, self.ids, self.f, self.fd, self.xb, self.nbr, self.nnb, self.pairs,
            self.links, self.terms, self.sc, self.isc, self.prm, self.icnt, self.facc, self.hist,
            self.obs, self.fstep, self.ftime, self.fx, self.fv)
        self.advance(self.step)  # compiles (or loads) the step kernel now, not in the first chunk
        self.initial_temperature = float(self.obs[0, 2])
        frac = self.scene.run.stop_temperature_fraction
        if frac > 0.0:
            self.set_param("stop_temperature", frac * self.initial_temperature)

    def advance(self, end_step: int) -> int:
        """Run the kernel until ``end_step`` or an earlier status; returns the status code."""
        status, self.nbr, self.pairs, self.terms = self.kernel.run_chunk(
            self.x, self.v, self.ids, self.f, self.fd, self.xb, self.nbr, self.nnb, self.pairs,
            self.links, self.terms, self.sc, self.isc, self.prm, self.icnt, self.facc, self.rng,
            self.hist, self.events, self.obs, self.fstep, self.ftime, self.fx, self.fv, end_step)
        return int(status)

    def evaluate_forces(self) -> tuple[np.ndarray, float, float]:
        """Rebuild the list at the current x and return (F, pair energy, dissipative part of F)
        as the kernel computes them (for tests and references; the step loop does this itself)."""
        k = self.kernel
        p = self.kernel.slots.prm
        self.nbr = k.build_list(self.x, self.prm[p["lx"]], self.prm[p["ly"]],
                                self.prm[p["r_list"]], self.nbr, self.nnb)
        self.xb[:] = self.x
        self._lay_out_pairs()
        k.compute_forces(self.x, self.v, self.f, self.fd, self.sc[0], self.sc[2], self.isc[0],
                         self.pairs, self.counter("pairs"), self.links, self.terms, self.prm)
        return self.f.copy(), float(self.sc[0].sum()), self.fd.copy()

    def take_observables(self) -> np.ndarray:
        c = self.kernel.slots.counter["obs_pending"]
        rows = self.obs[: self.icnt[c]].copy()
        self.icnt[c] = 0
        return rows

    def take_frames(self):
        """The pending frames (step, time, x, v). The position and velocity buffers are handed
        over whole and replaced by fresh ones: no copy, and the caller may keep them while the
        kernel fills the new ones (the runner writes them in the background)."""
        c = self.kernel.slots.counter["frames_pending"]
        k = self.icnt[c]
        out = (self.fstep[:k].copy(), self.ftime[:k].copy(), self.fx[:k], self.fv[:k])
        if k:
            self.fx = np.empty_like(self.fx)
            self.fv = np.empty_like(self.fv)
        self.icnt[c] = 0
        return out

    def take_events(self) -> np.ndarray:
        c = self.kernel.slots.counter.get("events_pending")
        if c is None:
            return np.zeros((0, 3))
        rows = self.events[: self.icnt[c]].copy()
        self.icnt[c] = 0
        return rows

    # --- checkpoints ------------------------------------------------------------------------
    #: Arrays saved whole in a checkpoint (``nbr`` is saved compactly, see :meth:`state`).
    STATE_ARRAYS = ("x", "v", "ids", "f", "fd", "xb", "nnb", "sc", "isc", "prm", "icnt", "facc", "rng",
                    "hist")
    #: Counters of the buffers that must be empty when a checkpoint is taken.
    PENDING = ("obs_pending", "frames_pending", "events_pending")

    def state(self) -> dict:
        """Everything the next step depends on, as arrays (views, not copies).

        The buffers must have been drained (take_*). The neighbour list is saved as its valid
        entries, row after row (``nbr_flat``), plus the capacity; entries past ``nnb[i]`` are
        never read by the kernel. The scratch arrays are saved too: the per-grain pair energy in
        ``sc[0]`` is what :meth:`energies` reports until the next step."""
        from granmd.errors import GranmdError

        for name in self.PENDING:
            c = self.kernel.slots.counter.get(name)
            if c is not None and self.icnt[c] != 0:
                raise GranmdError(f"internal: checkpoint with {self.icnt[c]} {name} rows not written")
        out = {name: getattr(self, name) for name in self.STATE_ARRAYS}
        out["nbr_flat"] = self.nbr[self._nbr_mask(self.nbr.shape[1])]
        out["nbr_capacity"] = np.int64(self.nbr.shape[1])
        out["step"] = np.int64(self.step)
        out["initial_temperature"] = np.float64(self.initial_temperature)
        return out

    def _nbr_mask(self, capacity: int) -> np.ndarray:
        """True at the valid entries of the neighbour list (row-major: row after row)."""
        return np.arange(capacity)[None, :] < self.nnb[:, None]

    def restore(self, state: dict) -> None:
        """Put a :meth:`state` back; the next :meth:`advance` continues bit for bit."""
        from granmd.errors import InputFileError

        for name in self.STATE_ARRAYS:
            have = getattr(self, name)
            if name == "ids" and name not in state:  # written before grains were ever reordered
                continue
            new = np.asarray(state[name])
            if new.shape != have.shape or new.dtype != have.dtype:
                raise InputFileError(f"checkpoint array {name} is {new.dtype}{list(new.shape)}, "
                                     f"this scene needs {have.dtype}{list(have.shape)}")
            setattr(self, name, np.ascontiguousarray(new).copy())
        cap = int(state["nbr_capacity"])
        flat = np.asarray(state["nbr_flat"], dtype=np.int32)
        if int(self.nnb.sum()) != len(flat) or (self.n and int(self.nnb.max()) > cap):
            raise InputFileError("checkpoint neighbour list does not match its row lengths")
        self.nbr = np.zeros((self.n, cap), np.int32)
        self.nbr[self._nbr_mask(cap)] = flat
        self._lay_out_pairs()
        self.initial_temperature = float(state["initial_temperature"])
        self.advance(self.step)  # compiles (or loads) the step kernel; advances no step

    def _lay_out_pairs(self) -> None:
        """The pair array (and for the parallel kernel the grains' pairs and the term buffer)
        from the rows; they are derived, not saved."""
        self.pairs, self.terms = self.kernel.lay_out(self.nbr, self.nnb, self.pairs, self.links,
                                                     self.terms, self.icnt)

    def positions(self) -> np.ndarray:
        """Positions in the grains' original order (memory order differs once they are sorted)."""
        out = np.empty_like(self.x)
        out[self.ids] = self.x
        return out

    def velocities(self) -> np.ndarray:
        """Velocities in the grains' original order."""
        out = np.empty_like(self.v)
        out[self.ids] = self.v
        return out

    # --- what is reported -------------------------------------------------------------------
    def observable_names(self) -> list[str]:
        from granmd.io import layout

        names = list(layout.CORE_OBSERVABLES)
        have = {e.name for e in self.kernel.effects}
        if "gravity" in have:
            names.append("gravitational_energy")
        if "damping" in have:
            names.append("dissipated_work")
        if "kicks" in have:
            names.append("kick_energy")
        if "temperature_reduction" in have:
            names.append("safeguard_energy")
        if "refeed" in have:
            names += ["refeed_energy", "silo_count", "exited"]
        return names

    def counters(self) -> dict[str, int]:
        skip = {"step", "since_build", "builds_interval", "builds_displacement", "builds_forced",
                "time_ref_step", "obs_pending", "frames_pending", "fault_particle",
                "events_pending", "pairs"}
        if not any(hasattr(e, "pair_dt_limit") or hasattr(e, "particle_dt_limit")
                   for e in self.kernel.effects):
            skip.add("slowed_steps")
        return {k: self.counter(k) for k in self.kernel.slots.counter if k not in skip}

    def neighbor_builds(self) -> dict[str, int]:
        return {"builds_interval": self.counter("builds_interval"),
                "builds_displacement": self.counter("builds_displacement"),
                "builds_forced": self.counter("builds_forced")}

    def energies(self) -> dict[str, float]:
        ke = 0.5 * float(np.sum(self.v * self.v))
        u = float(np.sum(self.sc[0]))
        return {"kinetic_energy": ke, "potential_energy": u, "total_energy": ke + u,
                "temperature": ke / self.n}

    def memory_bytes(self) -> int:
        arrays = [self.x, self.v, self.ids, self.f, self.fd, self.xb, self.nbr, self.nnb,
                  self.pairs, self.links, self.terms, self.sc, self.isc, self.hist, self.events,
                  self.obs, self.fstep, self.ftime, self.fx, self.fv]
        return int(sum(a.nbytes for a in arrays))


def steps_per_second_guess(n: int) -> float:
    """A first guess of the speed, for sizing the first chunk (≈ 30 ns per particle-step)."""
    return 1.0 / (30e-9 * max(n, 1)) if n else math.inf
