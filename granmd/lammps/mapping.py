"""Which parts of a scene map onto LAMMPS, and how: the table behind ``granmd lammps``.

Every scene key falls in one of four kinds (:data:`TABLE`, one rule per key; docs/
beyond_one_machine.md prints it):

- *exact*: LAMMPS computes the same model (cross-checked to round-off, tests/
  test_lammps_engine.py and the older cross-checks);
- *approximate*: a documented approximation exists; the key is accepted only under
  ``--approximate``, and what differs goes into the script's header;
- *refused*: no LAMMPS command computes it; a scene that sets it is refused with one line
  listing every such key (exit 2, nothing written);
- *granmd's*: run control that granmd keeps (output paths, the seed that draws the start, the
  checkpoint interval, which becomes LAMMPS's restart interval).

A key that the table does not know (a section added to granmd after this table) is refused
when its value differs from the default: "not mapped to LAMMPS yet".
"""

from __future__ import annotations

from dataclasses import dataclass, field

from granmd.config.sections import Scene
from granmd.errors import ConfigError

EXACT, APPROXIMATE, REFUSED, GRANMD = "exact", "approximate", "refused", "granmd"

#: key → (kind when the key is in effect, the LAMMPS side or why not). A key is "in effect" when
#: :func:`in_effect` says so (its value differs from the default, or it shapes an enabled part).
TABLE: dict[str, tuple[str, str]] = {
    "system.n_particles": (EXACT, "the data file's atoms"),
    "system.lx": (EXACT, "the box, `boundary p p p`"),
    "system.ly": (EXACT, "the box, `boundary p p p`"),
    "system.initial_ke": (EXACT, "the data file's velocities (granmd draws the start)"),
    "system.cutoff_factor": (EXACT, "`lj/cut` + `pair_modify shift yes` at 1, `lj/smooth/linear` "
                                    "beyond"),
    "grains.dispersity": (EXACT, "mono, bidisperse: one atom type per size; uniform, lognormal: "
                                 "per-atom diameters with hooke/hertz, with wca only binned "
                                 "into types (`--bin-sizes K`)"),
    "grains.size_ratio": (EXACT, "the diameters of the data file"),
    "grains.small_fraction": (EXACT, "the diameters of the data file"),
    "grains.min": (EXACT, "the diameters of the data file"),
    "grains.max": (EXACT, "the diameters of the data file"),
    "grains.spread": (EXACT, "the diameters of the data file"),
    "grains.mass": (EXACT, "`set type T mass m` (per-atom density where the sizes vary)"),
    "contact.model": (EXACT, "wca: `lj/cut` + `dpd/ext/tstat`; hooke, hertz: `pair_style "
                             "granular`"),
    "contact.kn": (EXACT, "the first number after `hooke`/`hertz`"),
    "contact.collision_time": (EXACT, "k_n resolved by granmd"),
    "contact.limit_damping": (EXACT, "`limit_damping`"),
    "friction.enabled": (EXACT, "`tangential linear_history`/`mindlin`, `fix nve/sphere disc` "
                                "(hooke and hertz; with wca refused: LAMMPS has no frictional "
                                "LJ contact)"),
    "friction.model": (EXACT, "`tangential linear_history` or `mindlin`"),
    "friction.mu": (EXACT, "the third tangential number"),
    "friction.kt": (EXACT, "the first tangential number"),
    "friction.gamma_t": (EXACT, "\"auto\": x_γt = 0.5; a fixed γ_t has no LAMMPS form (refused)"),
    "friction.inertia_factor": (EXACT, "0.5: `fix nve/sphere disc`; other values refused"),
    "friction.rolling_mu": (APPROXIMATE, "`rolling sds`: LAMMPS 22 Jul 2025 changes the rolling "
                                         "history's sign when a neighbour rebuild hands a contact "
                                         "to its other grain"),
    "friction.rolling_kr": (APPROXIMATE, "`rolling sds` (with rolling_mu)"),
    "friction.rolling_gamma": (APPROXIMATE, "`rolling sds` (with rolling_mu)"),
    "kicks.enabled": (EXACT, "`fix external` and granmd's driver: the same generator and draws; "
                             "under --approximate when granmd sorts the grains "
                             "(N ≥ neighbors.sort_from > 0), whose kicks then hit other grains"),
    "kicks.desired_ke": (EXACT, "the driver's σ = √desired_ke"),
    "dynamics.damping": (EXACT, "wca: `dpd/ext/tstat γ`; hooke/hertz: `damping velocity`"),
    "dynamics.restitution": (EXACT, "wca: γ resolved by granmd; hooke: `coeff_restitution`; "
                                    "hertz: `tsuji` with e′ (this LAMMPS build lacks the √2)"),
    "dynamics.restitution_speed": (EXACT, "resolved by granmd into γ or k_n"),
    "dynamics.dt": (EXACT, "`timestep`"),
    "dynamics.adaptive": (REFUSED, "LAMMPS's `fix dt/reset` limits a displacement, not granmd's "
                                   "pair closing rate"),
    "dynamics.max_move": (EXACT, "only with dynamics.adaptive"),
    "neighbors.interval": (EXACT, "`neigh_modify every 1 delay 0 check yes`: the list is the "
                                  "same, its rebuilds differ (summation order only)"),
    "neighbors.radius_factor": (EXACT, "`neighbor` skin (radius_factor − 1)·r_c"),
    "neighbors.sort_from": (EXACT, "LAMMPS sorts atoms its own way (`atom_modify sort`)"),
    "silo.enabled": (REFUSED, "walls, gravity and the re-feed: not mapped to LAMMPS yet"),
    "silo.aperture": (REFUSED, "the silo: not mapped to LAMMPS yet"),
    "silo.gravity": (REFUSED, "the silo: not mapped to LAMMPS yet"),
    "silo.wall_friction": (REFUSED, "granmd's mirror-image walls are not `fix wall/gran` "
                                    "(docs/contact_models.md#walls)"),
    "silo.unclog": (REFUSED, "unclogging blasts: no LAMMPS command"),
    "silo.unclog_after": (REFUSED, "unclogging blasts: no LAMMPS command"),
    "silo.unclog_radius": (REFUSED, "unclogging blasts: no LAMMPS command"),
    "silo.unclog_energy": (REFUSED, "unclogging blasts: no LAMMPS command"),
    "safeguards.close_cutoff": (REFUSED, "the close cutoff: no LAMMPS pair style"),
    "safeguards.temperature_reduction": (REFUSED, "temperature reduction: no LAMMPS command"),
    "safeguards.slow_time_down": (REFUSED, "slow time down: no LAMMPS command"),
    "safeguards.close_distance": (REFUSED, "the safeguards: no LAMMPS command"),
    "safeguards.ke_factor": (REFUSED, "temperature reduction: no LAMMPS command"),
    "safeguards.slow_factor": (REFUSED, "slow time down: no LAMMPS command"),
    "output.path": (GRANMD, "the H5MD file granmd writes"),
    "output.steps_per_display": (EXACT, "the dump interval"),
    "output.observables_every": (EXACT, "the thermo interval"),
    "output.flush_every": (GRANMD, "granmd's H5MD flushes"),
    "run.steps": (EXACT, "`run`"),
    "run.seed": (EXACT, "granmd's start and kick generator; the dpd seed"),
    "run.stop_temperature_fraction": (REFUSED, "the cooling stop: LAMMPS's `fix halt` checks "
                                               "another quantity on another schedule"),
    "run.threads": (GRANMD, "granmd's threads; LAMMPS uses MPI ranks"),
    "run.checkpoint_every": (GRANMD, "LAMMPS's `restart` interval"),
    "run.checkpoint_wall": (GRANMD, "granmd's own checkpoints"),
    "run.max_wall": (REFUSED, "a wall-time pause: not with --engine lammps"),
    "guards.ke_jump_factor": (GRANMD, "granmd's guard; LAMMPS stops on lost atoms instead"),
    "guards.collision_resolution": (EXACT, "checked by granmd before writing"),
    "initial.file": (EXACT, "read by granmd into the data file"),
    "initial.relax": (EXACT, "relaxed by granmd before the data file is written"),
    "initial.protocol": (EXACT, "packed by granmd (jam, compress) before the data file is "
                                "written"),
    "initial.force_tolerance": (EXACT, "granmd's packing, before the data file is written"),
    "initial.compression_rate": (EXACT, "granmd's packing, before the data file is written"),
    "initial.compression_drag": (EXACT, "granmd's packing, before the data file is written"),
    "initial.region": (EXACT, "granmd's insertion, before the data file is written"),
    "output.contacts_every": (REFUSED, "contact tables: LAMMPS's `compute pair/local` is not "
                                       "read back yet"),
    "adhesion.max_force": (REFUSED, "MercuryDPM's linear adhesion: no LAMMPS pair style"),
    "adhesion.stiffness": (REFUSED, "MercuryDPM's linear adhesion: no LAMMPS pair style"),
    "drag.coefficient": (REFUSED, "Stokes drag: `fix viscous` is not cross-checked yet"),
    "shear.enabled": (EXACT, "a triclinic box (tilt 0 in the data file), `fix deform 1 xy erate "
                             "γ̇ remap v flip yes`, `comm_modify vel yes`"),
    "shear.rate": (EXACT, "the erate γ̇ of `fix deform`"),
    "shear.pressure": (REFUSED, "granmd's box height relaxes as L_y ← L_y(1 + clip((P_yy − "
                                "P₀)/P₀, ±1)·dt/τ_p) with the pressure relative to the shear "
                                "profile; LAMMPS's `fix deform/pressure … y pressure` is another "
                                "feedback law (dL/dt = L·k·(P_t − P) from its own `compute "
                                "pressure`, optionally normalized and capped by max/rate)"),
    "shear.pressure_time": (REFUSED, "only with shear.pressure > 0"),
    "shear.start": (EXACT, "the data file's velocities (granmd adds the ramp to the start it "
                           "draws)"),
    "gravity.g": (REFUSED, "`fix gravity` is not cross-checked against granmd's field yet"),
    "gravity.angle": (REFUSED, "only with gravity.g > 0"),
    "hopper.enabled": (REFUSED, "the [hopper] builds [[walls]], a sink and a source: not mapped "
                                "to LAMMPS yet"),
    **{f"hopper.{k}": (REFUSED, "only with hopper.enabled") for k in (
        "half_angle", "outlet", "outlet_height", "source_height", "wall_friction",
        "obstacle_radius", "obstacle_height")},
}

#: Parts of a scene that are not keys of :meth:`Scene.flat` (an array of tables): part → why.
TABLES = {"walls": "granmd's [[walls]] are `fix wall/gran` and `wall/gran/region` with the "
                   "normal coefficients doubled (the mirror image: k_L = 2k_n, γ_L = 2γ) and "
                   "x_γt = ¼ (the torque's lever arm aside: docs/geometry_lammps.md, with the "
                   "cross-check); `granmd lammps` does "
                   "not write them yet (a segment has no LAMMPS region)",
          "sinks": "granmd's re-feed from a sink to a source (granmd/effects/sinks.py): no "
                   "LAMMPS command (`fix deposit`/`fix evaporate` insert and delete, not move)",
          "sources": "only with [[sinks]]"}

#: Keys shaping a part only while their part is enabled: key → the key that enables it.
DEPENDS = {
    "initial.force_tolerance": "initial.protocol", "initial.compression_rate": "initial.protocol",
    "initial.compression_drag": "initial.protocol",
    "friction.model": "friction.enabled", "friction.mu": "friction.enabled",
    "friction.kt": "friction.enabled", "friction.gamma_t": "friction.enabled",
    "friction.inertia_factor": "friction.enabled",
    "friction.rolling_kr": "friction.rolling_mu", "friction.rolling_gamma": "friction.rolling_mu",
    "kicks.desired_ke": "kicks.enabled",
    "dynamics.max_move": "dynamics.adaptive",
    "silo.aperture": "silo.enabled", "silo.gravity": "silo.enabled",
    "silo.wall_friction": "silo.enabled", "silo.unclog": "silo.enabled",
    "silo.unclog_after": "silo.unclog", "silo.unclog_radius": "silo.unclog",
    "silo.unclog_energy": "silo.unclog",
    "safeguards.close_distance": "safeguards.close_cutoff",
    "safeguards.ke_factor": "safeguards.temperature_reduction",
    "safeguards.slow_factor": "safeguards.slow_time_down",
    "adhesion.stiffness": "adhesion.max_force",
    "shear.rate": "shear.enabled", "shear.pressure": "shear.enabled",
    "shear.pressure_time": "shear.pressure", "shear.start": "shear.enabled",
    "gravity.angle": "gravity.g",
    **{f"hopper.{k}": "hopper.enabled" for k in (
        "half_angle", "outlet", "outlet_height", "source_height", "wall_friction",
        "obstacle_radius", "obstacle_height")},
}
NOT_YET = "not mapped to LAMMPS yet"


def _defaults() -> dict:
    return Scene().flat()


def in_effect(flat: dict, key: str, defaults: dict) -> bool:
    """Whether ``key`` matters: it differs from its default and, for a key of a part
    (:data:`DEPENDS`), that part is enabled."""
    if key in DEPENDS and not _truthy(flat.get(DEPENDS[key])):
        return False
    return flat.get(key) != defaults.get(key)


def _truthy(value) -> bool:
    return bool(value) and value != 0.0


@dataclass
class Verdict:
    """The scene's keys sorted by what LAMMPS can do with them."""

    refused: list[str] = field(default_factory=list)  # "key = value (why)"
    approximate: list[str] = field(default_factory=list)  # "key = value: what differs"

    def refuse(self, key, value, why):
        self.refused.append(f"{key} = {_shown(value)} ({why})")

    def approximate_(self, key, value, what):
        self.approximate.append(f"{key} = {_shown(value)}: {what}")


def _shown(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    return f"{value!r}"


def _special(scene, verdict: Verdict) -> None:
    """The combinations the per-key table cannot tell."""
    fr, c = scene.friction, scene.contact
    if fr.enabled and c.model == "wca":
        verdict.refuse("friction.enabled", True, "with contact.model = \"wca\": LAMMPS has no "
                                                 "frictional LJ contact")
    if fr.enabled and fr.gamma_t != "auto":
        verdict.refuse("friction.gamma_t", fr.gamma_t, "a fixed γ_t has no LAMMPS form")
    if fr.enabled and fr.inertia_factor != 0.5:
        verdict.refuse("friction.inertia_factor", fr.inertia_factor,
                       "`fix nve/sphere disc` integrates I = ½ m a² only")
    if fr.enabled and fr.rolling_mu > 0.0:
        verdict.approximate_("friction.rolling_mu", fr.rolling_mu, TABLE["friction.rolling_mu"][1])
    for part, why in TABLES.items():
        rows = getattr(scene, part)
        if rows:
            verdict.refused.append(f"[[{part}]] ({len(rows)} of them: {why})")
    n, sort_from = scene.system.n_particles, scene.neighbors.sort_from
    if scene.kicks.enabled and 0 < sort_from <= n:
        verdict.approximate_("kicks.enabled", True,
                             f"granmd sorts these {n} grains by cell (neighbors.sort_from = "
                             f"{sort_from}) and kicks the grain in memory slot i; LAMMPS's "
                             f"driver kicks atom i + 1: the same draws and statistics, other "
                             f"grains (neighbors.sort_from = 0 makes them the same)")


def judge(scene) -> Verdict:
    """The refused and the approximate parts of ``scene`` (nothing refused: it maps)."""
    verdict = Verdict()
    flat, defaults = scene.flat(), _defaults()
    special = {"friction.enabled", "friction.gamma_t", "friction.inertia_factor",
               "friction.rolling_mu", "friction.rolling_kr", "friction.rolling_gamma",
               "kicks.enabled"}
    for key, value in flat.items():
        if key in special or not in_effect(flat, key, defaults):
            continue
        kind, why = TABLE.get(key, (REFUSED, NOT_YET))
        if kind == REFUSED:
            verdict.refuse(key, value, why)
        elif kind == APPROXIMATE:
            verdict.approximate_(key, value, why)
    _special(scene, verdict)
    return verdict


def check(scene, where: str, approximate: bool) -> Verdict:
    """Raise ConfigError (one line, exit 2) listing every key of ``scene`` that does not map
    (and, without ``approximate``, every one that maps only approximately); else the verdict."""
    verdict = judge(scene)
    parts = list(verdict.refused)
    if not approximate:
        parts += [f"{a.split(':', 1)[0]} (only under --approximate: {a.split(': ', 1)[1]})"
                  for a in verdict.approximate]
    if parts:
        raise ConfigError(f"{where}: {len(parts)} part(s) of this scene do not map onto LAMMPS: "
                          + "; ".join(parts) + "; nothing was written")
    return verdict


def table_rows() -> list[tuple[str, str, str]]:
    """(key, kind, LAMMPS side) for every key of the table, in the scene's order, and every
    part of :data:`TABLES` (the docs' table)."""
    rows = [(key, *TABLE[key]) for key in _defaults() if key in TABLE]
    return rows + [(f"[[{part}]]", REFUSED, why) for part, why in TABLES.items()]
