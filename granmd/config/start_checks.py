"""The checks of a fresh start: ``initial.protocol``, ``initial.region`` and whether the grains
fit (the start lattice in the box, or the room between the ``[[walls]]``, granmd/wall_room.py)."""

from __future__ import annotations

from granmd.config.messages import _quoted
from granmd.errors import ConfigError

#: The densest start ``initial.protocol`` = jam or compress makes (random overlapping disks
#: minimised far beyond jamming, φ_J ≈ 0.84, hold overlaps of several per cent of a diameter).
MAX_PACKED_AREA_FRACTION = 0.95


def _protocol_checks(scene: Scene, where: str) -> None:
    """``initial.protocol`` jam or compress: a fresh start in a periodic box, at most
    MAX_PACKED_AREA_FRACTION, not also relaxed."""
    ini = scene.initial
    if ini.protocol == "insert":
        return
    what = f"initial.protocol = {ini.protocol!r}"
    if ini.file:
        raise ConfigError(f"{where}: {what} makes its own positions; it cannot start from "
                          f"initial.file = {_quoted(ini.file)} (set one of them)")
    if ini.relax:
        raise ConfigError(f"{where}: {what} with initial.relax = true: the packing is already "
                          f"{'minimised by FIRE' if ini.protocol == 'jam' else 'at rest'}; "
                          f"drop initial.relax")
    if scene.silo.enabled:
        raise ConfigError(f"{where}: {what} packs the grains in a periodic box; a silo "
                          f"(silo.enabled = true) is filled by its own feed")
    if scene.walls or ini.region:
        raise ConfigError(f"{where}: {what} packs the whole periodic box, without walls; a "
                          f"scene with {'[[walls]]' if scene.walls else 'initial.region'} "
                          f"starts by insertion (initial.protocol = 'insert')")
    if scene.area_fraction > MAX_PACKED_AREA_FRACTION:
        raise ConfigError(f"{where}: {what}: the area fraction {scene.area_fraction:.4g} exceeds "
                          f"{MAX_PACKED_AREA_FRACTION:g}; enlarge system.lx/system.ly or lower "
                          f"system.n_particles")


def _region_checks(scene: Scene, where: str) -> None:
    """``initial.region``: a fresh start's rectangle inside the box."""
    region = scene.initial.region
    if region and (scene.silo.enabled or scene.initial.file):
        why = ("a silo fills its whole box" if scene.silo.enabled
               else "initial.file gives the positions")
        raise ConfigError(f"{where}: initial.region = {list(region)} places a fresh start's "
                          f"grains; {why}")
    if region and not (0.0 <= region[0] and 0.0 <= region[1] and region[2] <= scene.system.lx
                       and region[3] <= scene.system.ly):
        raise ConfigError(f"{where}: initial.region = {list(region)} is not inside the box "
                          f"[0, {scene.system.lx:g}] × [0, {scene.system.ly:g}]")


def start_checks(scene, where: str) -> float:
    """Refuse a fresh start whose keys disagree or whose grains do not fit; returns the largest
    diameter over the base diameter (1 for a lognormal mixture, whose sizes are drawn)."""
    s, g = scene.system, scene.grains
    phi = scene.area_fraction
    largest = {"bidisperse": max(1.0, g.size_ratio) if 0.0 < g.small_fraction < 1.0 else
               (1.0 if g.small_fraction == 1.0 else g.size_ratio),
               "uniform": g.max}.get(g.dispersity, 1.0)
    placed = scene.initial.protocol == "insert" and not scene.initial.file  # (lattice fallback)
    _region_checks(scene, where)
    _protocol_checks(scene, where)
    if placed and (scene.walls or scene.initial.region):
        if g.dispersity != "lognormal" or not scene.sized:
            from granmd.wall_room import room_check

            room_check(scene, (largest if scene.sized else 1.0) * scene.cutoff, where)
    elif placed and scene.sized and g.dispersity != "lognormal":
        from granmd.scene import lattice_spacing

        d_max = largest * scene.cutoff
        margin = 0.5 * d_max if scene.silo.enabled else 0.0
        spacing = lattice_spacing(s.n_particles, s.lx, s.ly, margin, not scene.silo.enabled)[0]
        if spacing < d_max:
            raise ConfigError(
                f"{where}: the grains do not fit: area fraction {phi:.3f}; the densest start "
                f"lattice of {s.n_particles} grains in {s.lx:g} × {s.ly:g} has spacing "
                f"{spacing:.4g}, less than the largest diameter {d_max:.4g} "
                f"(grains.dispersity = {g.dispersity!r}); enlarge system.lx/system.ly or lower "
                f"system.n_particles, or pack them with initial.protocol = 'jam' (up to area "
                f"fraction {MAX_PACKED_AREA_FRACTION:g})")
    elif placed and not scene.sized:
        from granmd.scene import lattice_spacing

        margin = 0.5 * scene.cutoff if scene.silo.enabled else 0.0
        spacing = lattice_spacing(s.n_particles, s.lx, s.ly, margin, not scene.silo.enabled)[0]
        if spacing < scene.cutoff:
            raise ConfigError(
                f"{where}: the grains do not fit: area fraction N·π(r_c/2)²/(Lx·Ly) = {phi:.3f}; "
                f"the densest start lattice of {s.n_particles} grains in {s.lx:g} × {s.ly:g} has "
                f"spacing {spacing:.4g} < r_c = {scene.cutoff:.4g}; enlarge system.lx/system.ly "
                f"or lower system.n_particles, or pack them with initial.protocol = 'jam' (up "
                f"to area fraction {MAX_PACKED_AREA_FRACTION:g})")
    return largest
