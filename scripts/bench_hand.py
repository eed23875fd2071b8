"""The hand-written reference loop of ``scripts/bench.py --only effects``: a plain
velocity-Verlet WCA + damping loop on granmd's own neighbour list, against which the assembled
kernel is measured."""

from __future__ import annotations

import statistics
import time

import numpy as np
from numba import njit

from granmd.simulation import Simulation


def hand_written(sc, steps, repeats) -> float:
    """A plain velocity-Verlet loop with WCA + damping (γ = 100) on granmd's neighbour list of
    scene ``sc`` (one size, periodic, γ = 100), no hooks: what the assembled kernel is measured
    against. Median ns per particle-step of ``repeats`` runs of ``steps`` steps."""
    n = sc.system.n_particles
    sim = Simulation(sc, threads=1)
    sim.start()
    sim.advance(200)
    build = sim.kernel.build_list
    lx = ly = sc.system.lx
    rc2 = sc.cutoff**2
    r_list = sc.neighbors.radius_factor * sc.cutoff
    half_skin2 = (0.5 * (r_list - sc.cutoff)) ** 2
    rc, skin = sc.cutoff, r_list - sc.cutoff

    @njit(cache=True)
    def forces(x, v, f, nbr, nnb, gamma, rc2, lx, ly):
        f[:] = 0.0
        for i in range(x.shape[0]):
            fx = 0.0
            fy = 0.0
            for k in range(nnb[i]):  # row i: its neighbours j > i, each pair once
                j = nbr[i, k]
                dx = x[i, 0] - x[j, 0]
                dy = x[i, 1] - x[j, 1]
                if dx > 0.5 * lx:
                    dx -= lx
                elif dx < -0.5 * lx:
                    dx += lx
                if dy > 0.5 * ly:
                    dy -= ly
                elif dy < -0.5 * ly:
                    dy += ly
                r2 = dx * dx + dy * dy
                if r2 < rc2:
                    ir2 = 1.0 / r2
                    ir6 = ir2 * ir2 * ir2
                    vr = (v[i, 0] - v[j, 0]) * dx + (v[i, 1] - v[j, 1]) * dy
                    c = 24.0 * ir6 * (2.0 * ir6 - 1.0) * ir2 - gamma * vr * ir2
                    fx += c * dx
                    fy += c * dy
                    f[j, 0] -= c * dx
                    f[j, 1] -= c * dy
            f[i, 0] += fx
            f[i, 1] += fy

    @njit(cache=True)
    def run(x, v, f, xb, size, nbr, nnb, steps, dt, gamma, rc2, lx, ly, r_list, rc, skin,
            half_skin2):
        since = 0
        for _ in range(steps):
            most = 0.0
            for i in range(x.shape[0]):
                v[i, 0] += 0.5 * dt * f[i, 0]
                v[i, 1] += 0.5 * dt * f[i, 1]
                x[i, 0] += dt * v[i, 0]
                x[i, 1] += dt * v[i, 1]
                if x[i, 0] >= lx:
                    x[i, 0] -= lx
                elif x[i, 0] < 0.0:
                    x[i, 0] += lx
                if x[i, 1] >= ly:
                    x[i, 1] -= ly
                elif x[i, 1] < 0.0:
                    x[i, 1] += ly
                dx = x[i, 0] - xb[i, 0]
                dy = x[i, 1] - xb[i, 1]
                dx -= lx * np.rint(dx / lx)
                dy -= ly * np.rint(dy / ly)
                most = max(most, dx * dx + dy * dy)
            since += 1
            if since >= 10 or most > half_skin2:
                nbr = build(x, size, lx, ly, r_list, rc, skin, nbr, nnb)
                xb[:] = x
                since = 0
            forces(x, v, f, nbr, nnb, gamma, rc2, lx, ly)
            for i in range(x.shape[0]):
                v[i, 0] += 0.5 * dt * f[i, 0]
                v[i, 1] += 0.5 * dt * f[i, 1]
        return nbr

    args = (sim.x, sim.v, sim.f, sim.grains.xb, sim.grains.size, sim.nbr, sim.nnb)
    run(*args, 10, 0.001, 100.0, rc2, lx, ly, r_list, rc, skin, half_skin2)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(*args, steps, 0.001, 100.0, rc2, lx, ly, r_list, rc, skin, half_skin2)
        times.append(time.perf_counter() - t0)
    return 1e9 * statistics.median(times) / (steps * n)
