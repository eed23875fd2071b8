"""The start of the contact-model cross-checks: a compressed bidisperse periodic packing.

Independent of the granmd engine (numpy, scipy and LAMMPS). :func:`contact_packing_scene` —
random sequential addition at a low area fraction, then a LAMMPS compression (``fix deform``)
with a dissipative ``pair_style granular`` Hooke contact and a viscous drag to the target area
fraction; the final positions are the packing, with fresh random velocities and spins.
"""

from __future__ import annotations

import math
import os
import tempfile

import numpy as np

import lammps_reference as ref

#: Area fraction of the random sequential addition (RSA of disks jams near 0.55).
RSA_AREA_FRACTION = 0.35
#: The compression: Hooke k_n, normal dashpot γ_n, drag per mass, steps, dt.
COMPRESS_KN = 2000.0
COMPRESS_GAMMA = 20.0
COMPRESS_DRAG = 5.0
COMPRESS_STEPS = 4000
COMPRESS_DT = 1e-3
#: Steps at the final side after the compression (the overlaps relax from the squeeze's).
RELAX_STEPS = 300


def _rsa(diameters, lx, ly, rng):
    """Random sequential addition of disks of the given diameters (largest first) in a periodic
    box: each grain at a uniform position not overlapping the ones placed; deterministic in
    ``rng``."""
    from scipy.spatial import cKDTree  # noqa: PLC0415

    box = np.array([lx, ly])
    order = np.argsort(-diameters, kind="stable")
    x = np.empty((len(diameters), 2))
    placed = []
    dmax = float(diameters.max())
    tree, stale = None, 0

    def overlaps(p, di, candidates) -> bool:
        """Whether a disk of diameter di at p overlaps any of the placed ``candidates``."""
        for q in candidates:
            dx = p - x[q]
            dx -= box * np.round(dx / box)
            if dx @ dx < (0.5 * (di + diameters[q])) ** 2:
                return True
        return False

    for i in order:
        di = diameters[i]
        for _ in range(100_000):
            p = rng.random(2) * box
            near = ([placed[j] for j in tree.query_ball_point(p, 0.5 * (di + dmax))]
                    if tree is not None else [])
            if not overlaps(p, di, near) and not overlaps(p, di, placed[len(placed) - stale:]):
                break
        else:
            raise RuntimeError("random sequential addition found no free place")
        x[i] = p
        placed.append(i)
        stale += 1
        if stale >= 32:  # rebuild the tree of the placed grains now and then
            pts = x[placed]
            pts = np.mod(pts, box)
            tree = cKDTree(pts, boxsize=box)
            stale = 0
    return x


def overlaps(x, box, diameters):
    """δ_ij/d_small,ij of every overlapping pair of a periodic packing (δ = (d_i + d_j)/2 − r,
    d_small the smaller of the two diameters)."""
    from scipy.spatial import cKDTree  # noqa: PLC0415

    box = np.asarray(box, float)
    pts = np.mod(np.asarray(x, float), box)
    pts[pts >= box] -= box[np.nonzero(pts >= box)[1]]
    pairs = cKDTree(pts, boxsize=box).query_pairs(float(diameters.max()), output_type="ndarray")
    if not len(pairs):
        return np.empty(0)
    d = pts[pairs[:, 0]] - pts[pairs[:, 1]]
    d -= box * np.round(d / box)
    r = np.hypot(d[:, 0], d[:, 1])
    delta = 0.5 * (diameters[pairs[:, 0]] + diameters[pairs[:, 1]]) - r
    dsmall = np.minimum(diameters[pairs[:, 0]], diameters[pairs[:, 1]])
    keep = delta > 0.0
    return delta[keep] / dsmall[keep]


def _compress(x, diameters, masses, l0, l1, seed):
    """LAMMPS: the RSA packing in a box of side ``l0`` squeezed to ``l1`` by ``fix deform``
    (``remap x``) over COMPRESS_STEPS steps, grains at rest at the start, Hooke contacts with a
    normal dashpot and a drag −COMPRESS_DRAG·v; the final positions in [0, l1)."""
    n = len(x)
    tmpdir = tempfile.TemporaryDirectory(prefix="granmd_lammps_")
    lmp = ref._lammps()(cmdargs=["-log", os.path.join(tmpdir.name, "log.lammps"),
                                 "-screen", "none", "-nocite"])
    try:
        lmp.commands_list([
            "units lj", "dimension 2", "atom_style sphere", "atom_modify map array",
            "boundary p p p", f"region box block 0.0 {l0!r} 0.0 {l0!r} -0.5 0.5",
            "create_box 1 box"])
        x3 = np.zeros((n, 3))
        x3[:, :2] = np.mod(x, l0)
        lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, x3.ravel().tolist())
        _, order = ref._local_order(lmp, n)
        lmp.numpy.extract_atom("radius")[order] = 0.5 * diameters
        lmp.numpy.extract_atom("rmass")[order] = masses
        lmp.commands_list([
            "pair_style granular",
            f"pair_coeff * * hooke {COMPRESS_KN!r} {COMPRESS_GAMMA!r} damping velocity "
            "tangential linear_nohistory 0 0",
            "comm_modify vel yes", "neighbor 0.3 bin", "neigh_modify every 1 delay 0 check yes",
            f"timestep {COMPRESS_DT!r}",
            "fix integrate all nve/sphere disc", "fix twod all enforce2d",
            f"fix drag all viscous {COMPRESS_DRAG!r}",  # F = −γ v on every grain
            f"fix squeeze all deform 1 x final 0.0 {l1!r} y final 0.0 {l1!r} remap x",
            f"run {COMPRESS_STEPS}", "unfix squeeze", f"run {RELAX_STEPS}"])
        _, order = ref._local_order(lmp, n)
        out = lmp.numpy.extract_atom("x")[order, :2].copy()
        lo = lmp.extract_box()[0]
    finally:
        lmp.close()
        tmpdir.cleanup()
    return np.mod(out - np.array(lo[:2]), l1)


def contact_packing_scene(n=1024, area_fraction=0.8, size_ratio=1.4, seed=1,
                          kinetic_energy=1.0, spin=1.0):
    """A compressed bidisperse periodic packing: ``(x, v, omega, box, size, mass)``.

    ``size`` = d_i/d, d = 2^(1/6) (granmd's r_c): N/2 grains of 1 and N/2 of ``size_ratio`` in a
    random order; ``mass`` = size² (granmd's ``grains.mass = "area"``). Square periodic box with
    Σπd_i²/4 / L² = ``area_fraction``. Positions: random sequential addition at
    :data:`RSA_AREA_FRACTION`, then the LAMMPS compression of :func:`_compress` to the target
    side, from rest; the grains overlap a little where the compression pushes them together
    (max δ/d_small 1–3 %, :func:`overlaps`). Velocities: Gaussian, Σm_i v_i = 0, rescaled so that
    Σ½m_i|v_i|²/N = ``kinetic_energy``; spins ω_i Gaussian with Σω_i²/N = ``spin``². Deterministic
    in ``seed`` (numpy PCG64; LAMMPS serial is deterministic).
    """
    n = int(n)
    if n < 2 or n % 2:
        raise ValueError(f"n must be even and ≥ 2, not {n}")
    rng = np.random.default_rng(seed)
    size = np.full(n, float(size_ratio))
    size[: n // 2] = 1.0
    size = size[rng.permutation(n)]
    mass = size * size
    diam = size * ref.TWO_SIXTH
    area = float(np.sum(np.pi * diam * diam / 4.0))
    l1 = math.sqrt(area / area_fraction)
    l0 = math.sqrt(area / RSA_AREA_FRACTION)
    x = _compress(_rsa(diam, l0, l0, rng), diam, mass, l0, l1, seed)
    v = rng.standard_normal((n, 2))
    v -= (mass[:, None] * v).sum(axis=0) / mass.sum()
    v *= math.sqrt(kinetic_energy / (0.5 * np.sum(mass[:, None] * v * v) / n))
    w = rng.standard_normal(n)
    w *= spin / math.sqrt(np.mean(w * w))
    return x, v, w, (l1, l1), size, mass
