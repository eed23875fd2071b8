"""From a validated scene to what the kernel needs: run-time numbers and the initial state.

Initial state (a fresh start): random positions with no pair closer than r_c by random
sequential insertion; when insertion cannot place every grain (or the area fraction is beyond
what it reaches, ≈ 0.547 in 2D), a jittered triangular lattice. Velocities of equal magnitude
in random directions, total momentum removed, then rescaled so the mean kinetic energy per grain
is exactly ``initial_ke``. Or the last frame of an H5MD file (``initial.file``). With
``initial.relax`` the positions are then relaxed by FIRE (:mod:`granmd.relax`). With
``initial.protocol`` = jam or compress the positions are a packing made by :mod:`granmd.packing`
instead of the insertion (the velocities drawn after it, as after the insertion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granmd import rng as _rng
from granmd.engine.neighbors import grid_shape
from granmd.errors import InputFileError
from granmd.closest import closest_pair, closest_scaled_pair  # noqa: F401 (re-exported)
from granmd.initial_file import read_initial_file, sizes_from_file
from granmd.insertion import (_NO_WALLS, RSA_ATTEMPTS_PER_GRAIN, _between_walls,  # noqa: F401
                              _insert_random)

#: Above this area fraction random insertion is not tried (its 2D jamming limit is ≈ 0.547).
RSA_MAX_AREA_FRACTION = 0.45
#: Most histogram bins; beyond it the bin width is widened (large N makes 2·KE/N tiny).
MAX_HISTOGRAM_BINS = 100_000


@dataclass
class InitialState:
    x: np.ndarray
    v: np.ndarray
    placement: str  # "random", "lattice", "file", or the packing's protocol "jam", "compress"
    note: str = ""
    relaxation: object = None  # a granmd.relax.Relaxation when initial.relax or a packing
    # protocol (initial.protocol) moved the grains
    size: np.ndarray | None = None  # d_i / r_c per grain (None: all 1)
    mass: np.ndarray | None = None  # m_i per grain (None: all 1)
    omega: np.ndarray | None = None  # angular velocity per grain (None: at rest)
    theta: np.ndarray | None = None  # angle per grain (None: 0)

    def sizes(self) -> np.ndarray:
        return np.ones(len(self.x)) if self.size is None else self.size

    def masses(self) -> np.ndarray:
        return np.ones(len(self.x)) if self.mass is None else self.mass


def draw_sizes(scene, state) -> np.ndarray:
    """Each grain's diameter over the base diameter r_c, drawn from the run's generator:
    bidisperse — round(small_fraction·N) grains of 1 and the rest of size_ratio, assigned in a
    random order (Fisher–Yates); uniform — min + (max − min)·U; lognormal — exp(μ + s·Z) with
    s² = ln(1 + spread²), μ = −s²/2, so the mean is 1 and the coefficient of variation is
    ``spread`` (Z by Box–Muller)."""
    g, n = scene.grains, scene.system.n_particles
    out = np.ones(n)
    if g.dispersity == "bidisperse":
        out[int(round(g.small_fraction * n)):] = g.size_ratio
        for k in range(n - 1, 0, -1):
            j = _rng.below(state, k + 1)
            out[k], out[j] = out[j], out[k]
    elif g.dispersity == "uniform":
        for i in range(n):
            out[i] = g.min + (g.max - g.min) * _rng.uniform(state)
    elif g.dispersity == "lognormal":
        s = math.sqrt(math.log1p(g.spread**2))
        for i in range(0, n, 2):
            z0, z1 = _rng.normal_pair(state)
            out[i] = math.exp(-0.5 * s * s + s * z0)
            if i + 1 < n:
                out[i + 1] = math.exp(-0.5 * s * s + s * z1)
    return out


def masses_for(scene, size: np.ndarray) -> np.ndarray:
    """m_i = (d_i/r_c)² (``grains.mass = "area"``: disks of one density) or 1 (``"equal"``)."""
    return size * size if scene.grains.mass == "area" else np.ones_like(size)


def temperature_scale(scene) -> float:
    """An energy scale per grain for histogram ranges and the KE-jump guard floor."""
    t = max(scene.system.initial_ke, 1.0)
    if scene.kicks.enabled:
        t = max(t, scene.kicks.desired_ke)
    if scene.silo.enabled:
        t = max(t, scene.silo.gravity * scene.system.ly)
    return t


def histogram_bins(scene) -> tuple[float, float, int]:
    """(bin width, lowest v_x/v_y edge, number of bins) of the velocity histograms.

    The seed's bin width 2·initial_ke/N, over ±8√T (T the scene's temperature scale: eight
    standard deviations of a velocity component); widened when that needs more than
    MAX_HISTOGRAM_BINS bins.
    """
    s = scene.system
    vmax = 8.0 * math.sqrt(temperature_scale(scene))
    width = 2.0 * (s.initial_ke if s.initial_ke > 0 else temperature_scale(scene)) / s.n_particles
    if width > 0.0 and 2.0 * vmax / width <= MAX_HISTOGRAM_BINS:  # (no division by 0 or inf)
        nbins = math.ceil(2.0 * vmax / width)
    else:
        nbins = MAX_HISTOGRAM_BINS
        width = 2.0 * vmax / nbins
    return width, -0.5 * nbins * width, nbins


def engine_numbers(scene, largest: float = 1.0) -> dict[str, float]:
    """The engine's own run-time numbers (see ``granmd.engine.ENGINE_PARAMS``); ``largest``:
    the largest d_i/r_c of the grains. With one size the list radius is radius_factor·r_c; with
    several, a pair is listed within its contact distance plus the skin (radius_factor − 1)·r_c,
    and the cells are as wide as the largest pair's. A pair term that acts beyond contact
    (``granmd.effects.pair_reach``) adds its reach to both (``skin`` is the listing margin
    beyond contact; the rebuild criterion ``half_skin2`` keeps the skin alone)."""
    from granmd.effects import pair_reach

    s, n, o = scene.system, scene.neighbors, scene.output
    rc = scene.cutoff
    reach = pair_reach(scene)  # a pair term acting beyond contact (adhesion) widens the list
    r_list = n.radius_factor * rc + reach
    if scene.sized:
        r_list = largest * rc + (n.radius_factor - 1.0) * rc + reach
    width, vmin, _ = histogram_bins(scene)
    return {
        "lx": s.lx, "ly": s.ly, "dt": scene.dynamics.dt, "rc": rc, "rc2": rc * rc,
        "r_list": r_list, "skin": (n.radius_factor - 1.0) * rc + reach, "pair_reach": reach,
        "inertia_factor": scene.friction.inertia_factor,
        "inverse_inertia": 1.0 / (scene.friction.inertia_factor * (0.5 * rc) ** 2),  # base grain
        "half_skin2": (0.5 * (n.radius_factor * rc - rc)) ** 2, "interval": float(n.interval),
        "obs_every": float(o.observables_every), "frame_every": float(o.steps_per_display),
        "stop_temperature": -1.0,  # set by the run from the initial temperature
        "ke_jump_factor": scene.guards.ke_jump_factor,
        "ke_floor": s.n_particles * temperature_scale(scene),
        "hist_width": width, "hist_vmin": vmin,
    }


def lattice_spacing(n, lx, ly, margin, periodic):
    """(closest site distance, nx, ny, sx, sy) of the best row lattice holding n sites: rows
    alternately shifted by half a spacing (a stretched triangular lattice), the row count chosen
    to maximise the closest distance."""
    w, h = lx - 2 * margin, ly - 2 * margin
    best = None
    ny0 = math.sqrt(n * max(h, 0.0) / max(w, 1e-300))
    for ny in range(max(1, min(n, int(ny0 / 3))), min(n, int(3 * ny0) + 2) + 1):
        nx = math.ceil(n / ny)
        sx = lx / nx if periodic else w / (nx + 0.5)
        sy = ly / ny if periodic else h / ny
        dmin = min(sx, math.hypot(0.5 * sx, sy), 2 * sy) if ny > 1 else sx
        if periodic and ny % 2 == 1 and ny > 1:
            dmin = min(dmin, sy)  # rows 0 and ny−1 are unshifted neighbours across the edge
        if periodic and ny == 1:
            dmin = min(dmin, ly)
        if best is None or dmin > best[0]:
            best = (dmin, nx, ny, sx, sy)
    return best


def _lattice(n, lx, ly, margin, rc, periodic, state):
    """N sites of :func:`lattice_spacing`'s lattice drawn at random, each jittered within a disk
    that keeps every pair at least r_c apart."""
    dmin, nx, ny, sx, sy = lattice_spacing(n, lx, ly, margin, periodic)
    if dmin < rc:
        return None, dmin
    iy, ix = np.divmod(np.arange(nx * ny), nx)
    shift = 0.5 * (iy % 2)
    if periodic:
        sites = np.stack([(ix + shift) * sx, (iy + 0.5) * sy], axis=1)
    else:
        sites = np.stack([margin + (ix + shift + 0.25) * sx, margin + (iy + 0.5) * sy], axis=1)
    # choose N of the sites at random (Fisher–Yates on the run's generator)
    idx = np.arange(len(sites))
    for k in range(len(idx) - 1, 0, -1):
        j = _rng.below(state, k + 1)
        idx[k], idx[j] = idx[j], idx[k]
    x = sites[np.sort(idx[:n])].copy()
    jitter = 0.5 * (dmin - rc) * 0.999
    for i in range(n):
        r = jitter * math.sqrt(_rng.uniform(state))
        a = 2 * math.pi * _rng.uniform(state)
        x[i, 0] += r * math.cos(a)
        x[i, 1] += r * math.sin(a)
    if periodic:
        x[:, 0] %= lx
        x[:, 1] %= ly
    return x, dmin


def random_velocities(n: int, ke: float, state) -> np.ndarray:
    """Equal speeds in random directions, zero total momentum, mean KE per grain exactly ``ke``."""
    angles = np.array([2 * math.pi * _rng.uniform(state) for _ in range(n)])
    v = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    v -= v.mean(axis=0)
    current = 0.5 * float(np.sum(v * v)) / n
    if ke == 0.0 or current == 0.0:
        return np.zeros((n, 2))
    return v * math.sqrt(ke / current)


def mass_weighted_velocities(v: np.ndarray, mass: np.ndarray, ke: float) -> np.ndarray:
    """``v`` with the total momentum Σm_i v_i removed and rescaled so that Σ½m_i|v_i|²/N = ke
    (equal speeds before: each grain's direction is kept)."""
    v = v - (mass[:, None] * v).sum(axis=0) / mass.sum()
    current = 0.5 * float(np.sum(mass[:, None] * v * v)) / len(v)
    if ke == 0.0 or current == 0.0:
        return np.zeros_like(v)
    return v * math.sqrt(ke / current)


def initial_positions(scene, state, size=None) -> tuple[np.ndarray, str, str]:
    """Positions of grains of diameters size·r_c (None: one size): random insertion, or the
    jittered lattice with sites at least the largest diameter apart."""
    s = scene.system
    periodic = not scene.silo.enabled
    n = s.n_particles
    size = np.ones(n) if size is None else size
    rc = scene.cutoff
    d_max = rc * float(size.max()) if scene.sized else rc
    margin = 0.0 if periodic else 0.5 * d_max
    note = ""
    if scene.walls or scene.initial.region:
        return _between_walls(scene, state, size, d_max)
    if scene.area_fraction <= RSA_MAX_AREA_FRACTION:
        ncx, ncy = grid_shape(s.lx, s.ly, d_max, n)
        x, placed = _insert_random(n, size, s.lx, s.ly, not periodic, rc, periodic,
                                   RSA_ATTEMPTS_PER_GRAIN * n, state, ncx, ncy,
                                   np.array([0.0, 0.0, s.lx, s.ly]), *_NO_WALLS)
        if placed == n:
            return x, "random", ""
        note = f"random insertion placed {placed} of {n} grains; "
    else:
        note = f"area fraction {scene.area_fraction:.3f} is beyond random insertion; "
    x, dmin = _lattice(n, s.lx, s.ly, margin, d_max, periodic, state)
    if x is None:
        raise InputFileError(
            f"cannot place {n} grains of diameter up to {d_max:.4g} in a {s.lx:g} × {s.ly:g} box "
            f"(the best lattice spacing is {dmin:.4g}); enlarge the box or lower system.n_particles")
    return x, "lattice", note + "using a jittered lattice"


def initial_state(scene, state, kernel=None) -> InitialState:
    """The state at step 0, drawing from the run's generator ``state``; with ``initial.relax``
    the positions relaxed by FIRE on ``kernel``'s forces (:mod:`granmd.relax`; None: the
    scene's serial kernel), the velocities kept as drawn or read. A start read from a file or
    relaxed is refused when the scene's dt cannot integrate its closest pair
    (:func:`granmd.resolution.check_separation`); a fresh start has no pair closer than r_c."""
    from granmd import resolution

    s = scene.system
    periodic = not scene.silo.enabled
    if scene.initial.file:
        x, v, per_grain = read_initial_file(scene)
        size, mass = sizes_from_file(scene, per_grain)
        init = InitialState(x, v, "file", size=size, mass=mass,
                            omega=per_grain.get("angular_velocity"),
                            theta=per_grain.get("angle"))
        if (init.omega is None) != (init.theta is None):
            init.omega = init.omega if init.omega is not None else np.zeros(len(x))
            init.theta = init.theta if init.theta is not None else np.zeros(len(x))
        where = f"initial.file {scene.initial.file!r}"
        if scene.walls:
            from granmd.wall_room import file_start_check

            file_start_check(scene, x, where)
    else:
        size = draw_sizes(scene, state) if scene.sized else None
        packed = scene.initial.protocol != "insert"
        if packed:
            from granmd.packing import packed_positions

            x, placement, note, relaxation = packed_positions(scene, state, size, kernel)
        else:
            x, placement, note = initial_positions(scene, state, size)
        v = random_velocities(s.n_particles, s.initial_ke, state)
        mass = None if size is None else masses_for(scene, size)
        if mass is not None:  # the mean kinetic energy per grain is initial_ke, with the masses
            v = mass_weighted_velocities(v, mass, s.initial_ke)
        init = InitialState(x, v, placement, note, size=size, mass=mass)
        where = "initial state"
        if packed:
            init.relaxation = relaxation
            where = f"initial.protocol = {scene.initial.protocol!r}: the packing"
    if not (scene.initial.file or scene.initial.relax or init.relaxation is not None):
        return _ramped(scene, init)
    def closest(x):
        if init.size is None:
            return closest_pair(x, s.lx, s.ly, periodic)
        return closest_scaled_pair(x, init.size, scene.cutoff, s.lx, s.ly, periodic)

    d, i, j = closest(init.x)
    i, j = min(i, j), max(i, j)
    if scene.initial.relax:
        from granmd.relax import relax

        if d <= 0.0:  # no direction to push them apart: refused as unrelaxed
            resolution.check_separation(scene, d, i, j, where, relaxed=False)
        init.x, init.relaxation = relax(scene, init.x, kernel, init.size)
        d, i, j = closest(init.x)
        i, j = min(i, j), max(i, j)
        where += " relaxed"
    resolution.check_separation(scene, d, i, j, where,
                                scene.initial.relax or init.relaxation is not None)
    return _ramped(scene, init)


def _ramped(scene, init: InitialState) -> InitialState:
    """A drawn start of a sheared box with ``shear.start = "ramp"``: u_x = γ̇ (y − L_y/2) added
    to the velocities at the grains' final (relaxed or packed) heights (LAMMPS ``velocity
    ramp``); a start read from a file keeps its velocities."""
    if scene.shear.enabled and scene.shear.start == "ramp" and not scene.initial.file:
        init.v = init.v.copy()
        init.v[:, 0] += scene.shear.rate * (init.x[:, 1] - 0.5 * scene.system.ly)
    return init
