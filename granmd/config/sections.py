"""The scene's sections: one pydantic model per TOML table, every key with its default, seed
name, unit and allowed range (the field metadata), and the whole :class:`Scene`."""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

from granmd.config.base import _Section, _key
from granmd.config.geometry import Gravity, Shear, Wall
from granmd.config.hopper import Hopper
from granmd.config.openings import Sink, Source
from granmd.config.start_section import Initial

TWO_SIXTH = 2.0 ** (1.0 / 6.0)
#: Explicit pairwise damping is stable while dt·λ_max ≤ 2, λ_max ≤ 2γ·z (Gershgorin bound on
#: the damping matrix of a grain with z contacts); z = 6 in a close-packed 2D layer gives
#: γ·dt ≤ 1/6.
MAX_GAMMA_DT = 1.0 / 6.0


#: Largest step count, stride or interval: 10¹³ steps of a 64-grain scene take years, and every
#: step number stays exact in the kernel's float64 parameters (2⁵³ ≈ 9·10¹⁵) and in HDF5 int64.
MAX_STEPS = 10**13


class System(_Section):
    n_particles: int = _key(64, "number of grains", seed="Number of Particles", ge=2, le=10_000_000)
    lx: float = _key(20.0, "box width", seed="Lx", unit="σ", gt=0.0, le=1e6)
    ly: float = _key(20.0, "box height", seed="Ly", unit="σ", gt=0.0, le=1e6)
    initial_ke: float = _key(10.0, "initial kinetic energy per particle",
                             seed="initial kinetic energy per particle", unit="ε", ge=0.0, le=1e8)
    cutoff_factor: float = _key(1.0, "cutoff r_c = cutoff_factor·2^(1/6)σ; r_c is the grain diameter",
                                seed="CutOff Factor / 2^(1/6)", ge=0.5, le=5.0)


class Grains(_Section):
    dispersity: Literal["mono", "bidisperse", "uniform", "lognormal"] = _key(
        "mono", "grain sizes: mono (every grain of the base diameter r_c), bidisperse (small "
                "grains of diameter r_c and large ones of size_ratio·r_c), uniform (diameters "
                "uniform in [min, max]·r_c) or lognormal (mean r_c, relative spread); drawn from "
                "the run's generator, or read from initial.file")
    size_ratio: float = _key(1.4, "bidisperse: diameter of a large grain over that of a small one",
                             gt=0.0, le=10.0)
    small_fraction: float = _key(0.5, "bidisperse: number fraction of small grains", ge=0.0,
                                 le=1.0)
    min: float = _key(0.8, "uniform: smallest diameter", unit="r_c", gt=0.0, le=10.0)
    max: float = _key(1.2, "uniform: largest diameter", unit="r_c", gt=0.0, le=10.0)
    spread: float = _key(0.2, "lognormal: standard deviation of the diameter over its mean "
                              "r_c (coefficient of variation)", ge=0.0, le=1.0)
    mass: Literal["area", "equal"] = _key(
        "area", "grain mass: area (m_i = (d_i/r_c)², a disk of the base grain's density) or "
                "equal (m_i = 1)")


class Contact(_Section):
    model: Literal["wca", "hooke", "hertz"] = _key(
        "wca", "the normal contact law: wca (the seed's shifted-force Lennard-Jones repulsion "
               "with the normal dashpot dynamics.damping), hooke (linear spring k_n·δ and "
               "dashpot, LAMMPS pair granular hooke) or hertz (k_n·a·δ, a = √(δR_eff), with "
               "Tsuji damping); see the Contact models page")
    kn: float | str = _key(
        "auto", "normal stiffness k_n of hooke (force per overlap, ε/σ²) or hertz (force per "
                "overlap and contact radius, ε/σ³); auto: from contact.collision_time",
        unit="ε/σ² (hooke), ε/σ³ (hertz)")
    collision_time: float = _key(
        0.05, "auto k_n: the duration of a head-on collision of two base grains (hooke: with "
              "its damping, at any speed; hertz: the elastic one at the impact speed "
              "dynamics.restitution_speed)", unit="τ", gt=0.0, le=1e6)
    limit_damping: bool = _key(False, "the normal force of hooke or hertz never attracts: the "
                                      "dashpot is cut where it would pull the grains together "
                                      "(LAMMPS limit_damping)")

    @field_validator("kn")
    @classmethod
    def _auto_or_stiffness(cls, value):
        """"auto", or a number > 0 and ≤ 10¹²."""
        if isinstance(value, str):
            if value != "auto":
                raise ValueError(f'expected "auto" or a number, not the text {value!r}')
            return value
        if not math.isfinite(value) or value <= 0.0 or value > 1e12:
            raise ValueError(f'expected "auto" or a number > 0 and ≤ 1e12, not {value!r}')
        return value


class Friction(_Section):
    enabled: bool = _key(False, "tangential friction with contact history (Cundall–Strack, the "
                                "LAMMPS linear_history form) and rotating grains")
    model: Literal["linear_history", "mindlin"] = _key(
        "linear_history", "tangential law: linear_history (a spring k_t on the contact's "
                          "tangential displacement) or mindlin (k_t scaled by the contact "
                          "radius a, LAMMPS mindlin; contact.model = hertz only)")
    mu: float = _key(0.5, "Coulomb friction coefficient between grains: |F_t| ≤ μ|F_n|", ge=0.0,
                     le=1e3)
    kt: float | str = _key(
        "auto", "tangential spring stiffness k_t (mindlin: per contact radius, the spring k_t·a); "
                "auto: κ/(1 + κ) of the normal stiffness — hooke's and hertz's k_n, or the WCA "
                "contact's U″ at the closest approach of the head-on impact at "
                "dynamics.restitution_speed (κ = inertia_factor; 1/3 for disks: the tangential "
                "and normal contact periods match)", unit="ε/σ² (mindlin: ε/σ³)")
    gamma_t: float | str = _key(
        "auto", "tangential damping γ_t of the contact point's slip velocity; auto: half the "
                "normal damping γ", unit="(mε)^(1/2)/σ")
    inertia_factor: float = _key(0.5, "moment of inertia I = inertia_factor·m·(d/2)² (0.5: a "
                                      "uniform disk)", gt=0.0, le=1.0)
    rolling_mu: float = _key(0.0, "rolling resistance: Coulomb limit μ_r of the rolling force "
                                  "(|F_r| ≤ μ_r|F_n|; 0: no rolling resistance; LAMMPS rolling "
                                  "sds)", ge=0.0, le=1e3)
    rolling_kr: float = _key(0.0, "rolling resistance: stiffness k_r of the rolling spring on "
                                  "the contact's rolling displacement (R_eff times the relative "
                                  "rotation); > 0 with rolling_mu > 0", unit="ε/σ²", ge=0.0,
                             le=1e12)
    rolling_gamma: float = _key(0.0, "rolling resistance: damping γ_r of the rolling velocity "
                                     "R_eff(ω_i − ω_j)", unit="(mε)^(1/2)/σ", ge=0.0, le=1e12)

    @field_validator("kt", "gamma_t")
    @classmethod
    def _auto_or_number(cls, value, info):
        """"auto", or a number: k_t > 0, γ_t ≥ 0 (both ≤ 10⁸)."""
        if isinstance(value, str):
            if value != "auto":
                raise ValueError(f'expected "auto" or a number, not the text {value!r}')
            return value
        if not math.isfinite(value) or value > 1e8 or (
                value <= 0.0 if info.field_name == "kt" else value < 0.0):
            bound = "> 0" if info.field_name == "kt" else "≥ 0"
            raise ValueError(f'expected "auto" or a number {bound} and ≤ 1e8, not {value!r}')
        return value


class Kicks(_Section):
    enabled: bool = _key(False, "give one random grain a new Maxwellian velocity every step",
                         seed="Give Random Kicks?")
    desired_ke: float = _key(5.0, "mean kinetic energy of a kicked grain (velocity variance per axis)",
                             seed="Desired KE per particle", unit="ε", ge=0.0, le=1e8)


class Dynamics(_Section):
    damping: float = _key(100.0, "pair damping γ between touching grains (0 turns damping off)",
                          seed="Damping Factor", unit="(mε)^(1/2)/σ", ge=0.0, le=1e8)
    restitution: float = _key(0.0, "coefficient of restitution e of a head-on pair, instead of "
                                   "damping: wca: γ is found from it at restitution_speed by the "
                                   "kernel's own two-grain runs, e averaged over the phase of the "
                                   "step at which contact begins (see granmd/restitution/); "
                                   "hooke, hertz: each pair's dashpot from e and its own reduced "
                                   "mass, so e holds for every pair and speed (0: not set, "
                                   "dynamics.damping is used)", ge=0.0, le=1.0)
    restitution_speed: float = _key(0.0, "impact speed of restitution: each grain's speed in the "
                                         "centre-of-mass frame of the head-on pair (they approach "
                                         "at twice it); 0: √(2·initial_ke), a grain with the "
                                         "initial kinetic energy", unit="σ/τ", ge=0.0, le=1e4)
    dt: float = _key(0.001, "time step", seed="dt", unit="τ", gt=0.0, le=0.1)
    adaptive: bool = _key(False, "limit each step so no grain moves more than max_move and no pair "
                                 "closes faster than the potential is resolved")
    max_move: float = _key(0.01, "adaptive step: largest displacement of a grain in one step",
                           unit="σ", gt=0.0, le=0.5)


class Neighbors(_Section):
    interval: int = _key(10, "rebuild the neighbour list every this many steps "
                             "(and whenever a grain moved more than half the skin)",
                         seed="Find Neighbor Time (steps)", unit="steps", ge=1, le=1_000_000)
    radius_factor: float = _key(1.3, "neighbour-list radius in units of r_c (skin 0.3·r_c)",
                                ge=1.0, le=10.0)
    sort_from: int = _key(1024, "from this N on, the grains are reordered in memory by cell at "
                                 "every list build, for locality (the output keeps the original "
                                 "order); 0: never", ge=0, le=10_000_000)


class Silo(_Section):
    enabled: bool = _key(False, "closed box with gravity and an aperture in the floor; grains that "
                                "leave are fed back at the top", seed="Silo Set-Up?")
    aperture: float = _key(5.0, "width of the aperture centred in the floor (a mixture: in mean "
                                "diameters ⟨d⟩ of its size distribution)", seed="Aperture Size",
                           unit="grain diameters", gt=0.0, le=1e6)
    gravity: float = _key(1.0, "gravitational acceleration along −y (silo scenes only)",
                          unit="σ/τ²", ge=0.0, le=1e6)
    wall_friction: float = _key(0.0, "friction coefficient μ against the walls and the floor "
                                     "(0: grain centres reflect, as the seed's point masses; "
                                     "> 0, with friction.enabled: soft frictional walls a grain "
                                     "touches within its radius, see granmd/effects/"
                                     "wall_friction.py)", ge=0.0, le=1e3)
    unclog: bool = _key(False, "unclogging: after a clog (no exit for unclog_after) the grains "
                               "within unclog_radius of the aperture's centre get a random kick "
                               "of total kinetic energy unclog_energy, an air blast as in "
                               "Zuriguel et al.'s experiments (see granmd/effects/unclog.py)")
    unclog_after: float = _key(10.0, "unclogging: a blast after this long without an exit (and "
                                     "again after as long if it did not free the outlet)",
                               unit="τ", gt=0.0, le=1e12)
    unclog_radius: float = _key(3.0, "unclogging: grains whose centre is within this distance "
                                     "of the aperture's centre are kicked (in the unit of "
                                     "aperture)", unit="grain diameters", gt=0.0, le=1e6)
    unclog_energy: float = _key(2.0, "unclogging: kinetic energy of one blast's kick, shared by "
                                     "the kicked grains", unit="ε", gt=0.0, le=1e12)


class Safeguards(_Section):
    close_cutoff: bool = _key(False, "a pair closer than close_distance on both axes feels no force",
                              seed="Have Close CutOff?")
    temperature_reduction: bool = _key(False, "a grain with KE above ke_factor·initial_ke is slowed "
                                              "to KE initial_ke", seed="Artificial Temperature Reduction?")
    slow_time_down: bool = _key(False, "the step is dt/slow_factor while any pair is closer than "
                                       "close_distance on both axes", seed="Slow Time Down?")
    close_distance: float = _key(0.15, "near-overlap distance on each axis", unit="σ", gt=0.0, le=1.0)
    ke_factor: float = _key(1000.0, "temperature reduction threshold, in units of initial_ke",
                            gt=1.0, le=1e12)
    slow_factor: float = _key(100.0, "slow time down: the step is divided by this", gt=1.0, le=1e6)


class Output(_Section):
    path: str = _key("out.h5", "output HDF5 file (H5MD layout)", min_length=1)
    steps_per_display: int = _key(1, "write positions and velocities every this many steps",
                                  seed="steps per display", unit="steps", ge=1, le=MAX_STEPS)
    observables_every: int = _key(1, "write temperature, energies and counters (and fill the "
                                     "velocity histograms) every this many steps", unit="steps",
                                  ge=1, le=MAX_STEPS)
    flush_every: int = _key(1000, "flush the file every this many position frames (and at the end)",
                            unit="frames", ge=1, le=MAX_STEPS)
    contacts_every: int = _key(0, "write every contact (grains, walls: forces, point, overlap, "
                                  "sliding, dissipated power) with every this many position "
                                  "frames, into /granmd/contacts (0: none; see docs/output.md)",
                               unit="frames", ge=0, le=MAX_STEPS)


class Run(_Section):
    steps: int = _key(68000, "number of steps", unit="steps", ge=0, le=MAX_STEPS)
    seed: int = _key(1, "random seed (initial state and kicks)", ge=0, le=2**63 - 1)
    stop_temperature_fraction: float = _key(0.0, "stop when T ≤ this fraction of the initial T "
                                                 "(0: never)", ge=0.0, lt=1.0)
    threads: int = _key(1, "threads of the force and neighbour kernels (0: all cores)", ge=0, le=1024)
    checkpoint_every: int = _key(0, "also write a resumable checkpoint into the output file every this "
                                    "many steps (0: only by wall time)", unit="steps", ge=0,
                                 le=MAX_STEPS)
    checkpoint_wall: float = _key(600.0, "write a resumable checkpoint at least this often in "
                                         "wall-clock time (0: only by steps)", unit="s", ge=0.0,
                                  le=1e9)
    max_wall: float = _key(0.0, "pause with a checkpoint before this much wall-clock time has passed "
                                "since the start (exit 0, status paused; --resume goes on; 0: no "
                                "limit)", unit="s", ge=0.0, le=1e9)


class Guards(_Section):
    ke_jump_factor: float = _key(100.0, "stop the run (exit 3) when the kinetic energy grows by more "
                                        "than this factor between two recorded steps (observations or frames; checked "
                                        "before the step is recorded; 0: off)",
                                 ge=0.0, le=1e300)
    collision_resolution: float = _key(
        0.7, "refuse a fixed dt whose ω·dt exceeds this at the closest approach of the hardest "
             "collision the scene can expect (checked at the start unless dynamics.adaptive; "
             "0: off; see granmd/resolution.py)", ge=0.0, le=2.0)


class Adhesion(_Section):
    max_force: float = _key(0.0, "adhesion: the pull f between grains in contact, falling "
                                 "linearly to 0 at a gap f/stiffness beyond contact (MercuryDPM's "
                                 "linear reversible adhesion; 0: none)", unit="ε/σ", ge=0.0,
                            le=1e8)
    stiffness: float = _key(0.0, "adhesion: the stiffness k of the pull beyond contact, "
                                 "F = −(f + k·δ) at a gap −δ; > 0 with max_force > 0",
                            unit="ε/σ²", ge=0.0, le=1e12)


class Drag(_Section):
    coefficient: float = _key(0.0, "Stokes drag F = −b·v of a still fluid on every grain (0: "
                                   "none; see granmd/effects/stokes_drag.py)",
                              unit="(mε)^(1/2)/σ", ge=0.0, le=1e8)


#: The scene's arrays of tables ([[walls]], [[sinks]], [[sources]]), validated apart.
TABLE_ARRAYS = ("walls", "sinks", "sources")


class Scene(BaseModel):
    """A whole scene: every section with its defaults."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    system: System = System()
    grains: Grains = Grains()
    kicks: Kicks = Kicks()
    contact: Contact = Contact()
    friction: Friction = Friction()
    dynamics: Dynamics = Dynamics()
    neighbors: Neighbors = Neighbors()
    silo: Silo = Silo()
    safeguards: Safeguards = Safeguards()
    output: Output = Output()
    run: Run = Run()
    guards: Guards = Guards()
    initial: Initial = Initial()
    adhesion: Adhesion = Adhesion()
    drag: Drag = Drag()
    shear: Shear = Shear()
    gravity: Gravity = Gravity()
    hopper: Hopper = Hopper()
    walls: tuple[Wall, ...] = ()  # [[walls]]: validated apart (config.geometry)
    sinks: tuple[Sink, ...] = ()  # [[sinks]], [[sources]]: validated apart (config.openings)
    sources: tuple[Source, ...] = ()

    # Derived numbers used throughout.
    @property
    def cutoff(self) -> float:
        """r_c = cutoff_factor·2^(1/6)σ, also the grain diameter."""
        return self.system.cutoff_factor * TWO_SIXTH

    @property
    def sized(self) -> bool:
        """Whether the grains come in several sizes (``grains.dispersity`` ≠ mono): the kernel
        then reads each pair's contact distance and each grain's mass."""
        return self.grains.dispersity != "mono"

    @property
    def mean_square_size(self) -> float:
        """⟨(d/r_c)²⟩ the size distribution gives (1 for one size)."""
        g = self.grains
        if g.dispersity == "bidisperse":
            return g.small_fraction + (1.0 - g.small_fraction) * g.size_ratio**2
        if g.dispersity == "uniform":
            return (g.min**2 + g.min * g.max + g.max**2) / 3.0
        if g.dispersity == "lognormal":
            return 1.0 + g.spread**2
        return 1.0

    @property
    def mean_size(self) -> float:
        """⟨d⟩/r_c the size distribution gives: a mixture's length unit (its aperture is
        ``silo.aperture``·⟨d⟩); 1 for one size."""
        g = self.grains
        if g.dispersity == "bidisperse":
            return g.small_fraction + (1.0 - g.small_fraction) * g.size_ratio
        if g.dispersity == "uniform":
            return 0.5 * (g.min + g.max)
        return 1.0

    @property
    def smallest_size(self) -> float:
        """The smallest d/r_c the size distribution can give (lognormal: 4 standard deviations
        of ln d below its mean, a 3·10⁻⁵ quantile)."""
        g = self.grains
        if g.dispersity == "bidisperse":
            return min(1.0, g.size_ratio) if g.small_fraction > 0.0 else g.size_ratio
        if g.dispersity == "uniform":
            return g.min
        if g.dispersity == "lognormal":
            s = math.sqrt(math.log1p(g.spread**2))
            return math.exp(-0.5 * s * s - 4.0 * s)
        return 1.0

    @property
    def lightest_mass(self) -> float:
        """The smallest grain mass the scene can hold (1 for one size or equal masses)."""
        if not self.sized or self.grains.mass == "equal":
            return 1.0
        return self.smallest_size**2

    @property
    def area_fraction(self) -> float:
        """N·π⟨d²⟩/4 over the box area (the expected value for drawn sizes)."""
        s = self.system
        return (s.n_particles * math.pi * (self.cutoff / 2.0) ** 2 * self.mean_square_size
                / (s.lx * s.ly))

    def flat(self) -> dict[str, Any]:
        """``{"section.key": value}`` for every key, in the documented order."""
        return {f"{sec}.{k}": v for sec, model in self if sec not in TABLE_ARRAYS
                for k, v in model.model_dump().items()}

    def to_toml(self) -> str:
        import tomli_w

        data = self.model_dump(exclude=set(TABLE_ARRAYS))
        for name in TABLE_ARRAYS:  # (a [hopper] makes its own: granmd/config/hopper.py)
            if getattr(self, name) and not self.hopper.enabled:
                data[name] = [w.table() for w in getattr(self, name)]
        return tomli_w.dumps(data)


SECTIONS: dict[str, type[_Section]] = {
    name: field.annotation for name, field in Scene.model_fields.items()
    if name not in TABLE_ARRAYS
}
