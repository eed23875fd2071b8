"""``[[sinks]]`` and ``[[sources]]`` (granmd/effects/sinks.py, granmd/config/openings.py) and
``[hopper]`` (granmd/config/hopper.py): a silo of walls with a sink discharges as the frictional
``[silo]``, re-fed grains never overlap a grain or a wall, the budget closes with the re-feed
energy, kill -9 + ``--resume`` is bitwise, bad input is refused in one line. Scenes without
sinks keep their kernel and trajectories: tests/test_golden.py."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from granmd.analysis.budget import EnergyBudget
from granmd.analysis.flow import SiloFlow
from granmd.config import scene_from_toml_text
from granmd.config.openings import distance_to_wall
from granmd.errors import ConfigError
from granmd.io.reader import RunFile
from granmd.scene import InitialState
from granmd.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("opening_start", ROOT / "scripts" / "opening_start.py")
opening_start = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(opening_start)

RC = 2 ** (1 / 6)
A = 0.5 * RC
FRICTION = "[friction]\nenabled = true\nmu = 0.5\n"
OUTPUT = "[output]\nobservables_every = 100\nsteps_per_display = 1000000\n"


def segment(p, q, mu=0.5):
    return (f"[[walls]]\nfrom = [{p[0]!r}, {p[1]!r}]\nto = [{q[0]!r}, {q[1]!r}]\n"
            f"friction = {mu!r}\n")


# --- a silo of walls against [silo] ------------------------------------------------------------
#: The silo compared: N = 350 frictional grains (μ = μ_w = 0.5) in 30σ × 30σ, aperture D = 5
#: diameters, 50 τ; the flow rate fitted from t = 10 τ (the pile has settled by then).
LX, LY, D, N, STEPS, T_FIT = 30.0, 30.0, 5.0, 350, 50000, 10.0
#: The floor of the walls' silo is Y_F above the box's bottom (the sink [0, 0, L_x, Y_F] is
#: below), its side walls and ceiling M from the box's edges (a grain pressed against one side
#: wall then never meets one pressed against the other through the periodic boundary).
Y_F, M = 1.1, 1.0


def frictional_silo(seed: int) -> str:
    """The frictional silo: soft walls a grain touches within its radius, the aperture's rims
    point contacts (granmd/effects/wall_friction.py), re-fed in a band r_c high below the
    ceiling."""
    return (f"[system]\nn_particles = {N}\nlx = {LX}\nly = {LY}\ninitial_ke = 0.0\n{FRICTION}"
            f"[silo]\nenabled = true\naperture = {D}\nwall_friction = 0.5\n[run]\nseed = {seed}\n"
            + OUTPUT)


def walls_silo(seed: int) -> str:
    """The same silo of [[walls]] (shifted by (M, Y_F) in a periodic box): the floor's two
    segments leave the aperture D·d between their ends, the side walls and the ceiling; a sink
    below the floor (a centre that crossed the floor's line) and the silo's re-feed band, a
    radius from the walls, as the source."""
    x0, x1, top = M, M + LX, LY + Y_F
    c, half = 0.5 * (x0 + x1), 0.5 * D * RC
    return (f"[system]\nn_particles = {N}\nlx = {LX + 2 * M}\nly = {top + M!r}\n"
            f"initial_ke = 0.0\n{FRICTION}[gravity]\ng = 1.0\n[run]\nseed = {seed}\n" + OUTPUT
            + segment((x0, Y_F), (c - half, Y_F)) + segment((c + half, Y_F), (x1, Y_F))
            + segment((x0, Y_F), (x0, top)) + segment((x1, Y_F), (x1, top))
            + segment((x0, top), (x1, top))
            + f"[[sinks]]\nregion = [0.0, 0.0, {LX + 2 * M}, {Y_F}]\n"
            + f"[[sources]]\nregion = [{x0 + A!r}, {top - A - RC!r}, {x1 - A!r}, {top - A!r}]\n")


def lattice_start(sc, region, seed: int, speed: float = 0.3) -> InitialState:
    """The grains on a lattice in ``region`` (scripts/opening_start.py) with random velocities
    of r.m.s. ``speed`` per component drawn from ``seed`` (so that seeds differ)."""
    x = opening_start.lattice_sites(region, sc.system.n_particles, 1.05 * RC, A, sc.walls)
    v = np.random.default_rng(seed).normal(0.0, speed, x.shape)
    return InitialState(x, v, "file")


def flow_rate(sim, steps: int) -> float:
    rows = []
    sim.start()
    status = sim.run_until(steps, sink=lambda batch: rows.append(batch.rows))
    assert int(status) == 0, status
    obs = np.concatenate(rows)
    cols = list(sim.observable_columns)
    return SiloFlow(t_from=T_FIT).compute(obs[:, cols.index("time")],
                                          obs[:, cols.index("silo_count")]).flow_rate


@pytest.mark.slow
def test_a_silo_of_walls_with_a_sink_discharges_as_the_frictional_silo():
    """Four seeds of each; W from the silo count's slope after 10 τ; each mean's error is the
    standard error of its four seeds (the seeds are independent runs). The two means agree within
    3 combined standard errors (measured: W = 3.80 ± 0.09 for [silo], 3.80 ± 0.05 for the walls;
    with the side walls at the box's edges, where grains pressed into opposite walls repel each
    other through the periodic boundary, the walls gave 4.04 ± 0.05, 2.4 combined standard
    errors off: four seeds resolve a 6 % difference only marginally; a 20 % wider aperture
    would change W by ~35 %, W ∝ (D − k)^{3/2})."""
    silo, walls = [], []
    for seed in (1, 2, 3, 4):
        silo.append(flow_rate(Simulation(scene_from_toml_text(frictional_silo(seed), "silo")),
                              STEPS))
        sc = scene_from_toml_text(walls_silo(seed), "walls")
        start = lattice_start(sc, (M, Y_F, M + LX, 0.9 * LY), seed)
        walls.append(flow_rate(Simulation(sc, initial=start), STEPS))
    se = [np.std(w, ddof=1) / math.sqrt(len(w)) for w in (silo, walls)]
    diff = abs(np.mean(silo) - np.mean(walls))
    assert min(np.mean(silo), np.mean(walls)) > 2.0  # both flow
    assert diff < 3.0 * math.hypot(*se), (silo, walls)


# --- re-feeds: free spots, the budget ----------------------------------------------------------
def hopper_of_two_sinks(n: int = 140, sized: bool = True, velocity: str = "") -> str:
    """A 60° hopper of 16σ × 36σ, outlet 6 diameters of the large grains, frictional
    bidisperse grains (1 : 1.4); sink 0 is the outlet itself (a grain in it may still touch the
    rims: the re-feed takes the wall potential away), sink 1 the whole bottom; the source is a
    band below the ceiling (its ``velocity`` optional)."""
    lx, ly, yo, d = 16.0, 36.0, 3.0, 1.4 * RC
    c, half = 0.5 * lx, 3.0 * d
    yt = yo + (0.5 * lx - half) / math.tan(math.radians(60.0))
    grains = "[grains]\ndispersity = \"bidisperse\"\nsize_ratio = 1.4\n" if sized else ""
    return (f"[system]\nn_particles = {n}\nlx = {lx}\nly = {ly}\ninitial_ke = 0.0\n{grains}"
            f"{FRICTION}[gravity]\ng = 1.0\n[output]\nobservables_every = 20\n"
            f"steps_per_display = 1000000\n"
            + segment((0.0, yt), (c - half, yo)) + segment((c + half, yo), (lx, yt))
            + segment((0.0, yt), (0.0, ly)) + segment((lx, yt), (lx, ly))
            + segment((0.0, ly), (lx, ly))
            + f"[[sinks]]\nregion = [{c - half!r}, 1.0, {c + half!r}, {yo - 0.3!r}]\n"
            + f"[[sinks]]\nregion = [0.0, 0.0, {lx}, 1.0]\n"
            + f"[[sources]]\nregion = [{d!r}, {ly - 5.0!r}, {lx - d!r}, {ly - d!r}]\n"
            + velocity)


def sized_start(sc, seed: int = 1) -> InitialState:
    """Alternating grains of 1 and 1.4 diameters (masses ∝ area) on the lattice of the large
    ones, in the upper part of the hopper."""
    n = sc.system.n_particles
    size = np.where(np.arange(n) % 2 == 0, 1.0, 1.4)
    d = 1.4 * RC
    x = opening_start.lattice_sites((0.0, 6.5, sc.system.lx, sc.system.ly - 6.0), n, 1.05 * d,
                                    0.5 * d, sc.walls)
    v = np.random.default_rng(seed).normal(0.0, 0.3, x.shape)
    return InitialState(x, v, "file", size=size, mass=size**2)


def test_refed_grains_never_overlap_a_grain_or_a_wall():
    """In the frame of each step with an exit (a frame every step), each re-fed grain (named by
    the exit log) is at least its pair contact distance (d_i + d_j)/2 from every other grain
    and its radius from every wall: it sits where it was put (no drift since), so nothing
    looser would be right."""
    sc = scene_from_toml_text(hopper_of_two_sinks().replace("steps_per_display = 1000000",
                                                            "steps_per_display = 1"), "hopper")
    sim = Simulation(sc, initial=sized_start(sc))
    sim.start()
    frames, events = {}, []

    def take(batch):
        for step, x in zip(batch.frames[0], batch.frames[2]):
            frames[int(step)] = x
        events.append(batch.events)

    sim.run_until(10000, sink=take)
    d = sim.diameters()
    exits = [e for e in np.concatenate(events) if int(e[3]) == 0]
    for step, grain, _, _ in exits:
        x, i = frames[int(step)], int(grain)
        gap = np.hypot(*(x - x[i]).T) / (0.5 * (d + d[i]))
        gap[i] = np.inf
        assert gap.min() >= 1.0, (step, i, gap.min())
        assert min(distance_to_wall(w, x[i]) for w in sc.walls) >= 0.5 * d[i]
    assert len(exits) >= 60, len(exits)  # (85 exits in these 10 000 steps)


@pytest.mark.parametrize("velocity", ["", "velocity = [0.0, -1.0]\n"])
def test_the_budget_closes_with_the_refeed_energy(velocity):
    """The conserved sum (total energy + the budget terms with their signs: dissipated and
    friction work, rotational and gravitational energy, − re-feed energy) of a frictional
    bidisperse hopper with two sinks over 10 000 steps: its largest deviation is below 1e-3 of
    the re-feed energy booked (velocity Verlet's own error; measured 1.4e-5 of 3771 ε over 85
    exits, 1.1e-5 of 1215 ε over 31 with the source's velocity) — a re-feed not booked, or
    booked wrong by one grain's potential energy m g Δy ≈ 20 ε, would show. With a source velocity the kinetic energy it sets is booked too,
    and the re-fed grains leave with it."""
    sc = scene_from_toml_text(hopper_of_two_sinks(velocity=velocity), "budget")
    sim = Simulation(sc, initial=sized_start(sc))
    sim.start()
    rows, events = [], []

    def take(batch):
        rows.append(batch.rows)
        events.append(batch.events)

    sim.run_until(10000, sink=take)
    obs = np.concatenate(rows)
    cols = list(sim.observable_columns)
    conserved = obs[:, cols.index("total_energy")].copy()
    for o in sim.observables():
        if o.budget_sign is not None:
            conserved += o.budget_sign * obs[:, cols.index(o.name)]
    refeed = obs[-1, cols.index("refeed_energy")]
    assert obs[-1, cols.index("exited")] >= 25
    assert abs(refeed) > 500.0
    assert np.max(np.abs(conserved - conserved[0])) < 1e-3 * abs(refeed)
    assert sim.counters()["exits_unlogged"] == 0
    if velocity:  # the last exit's grain, if it came in this run's last step, has v = v_src
        sim.run_until(sim.step + 1)
        while True:
            batch = []
            sim.run_until(sim.step + 1, sink=lambda b: batch.append(b.events))
            ex = [e for e in np.concatenate(batch) if int(e[3]) == 0]
            if ex:
                break
        assert all(tuple(sim.velocities()[int(e[1])]) == (0.0, -1.0) for e in ex)


# --- kill -9 and --resume --------------------------------------------------------------------
@pytest.mark.slow
def test_kill9_then_resume_with_sinks_is_bitwise_identical(tmp_path):
    """A [hopper] of 200 grains (re-feeds draw from the run's generator, the source sets no
    velocity), killed (SIGKILL) mid-run and resumed: the file is the uninterrupted run's, bit
    for bit (tests/test_resume.py)."""
    from test_resume import assert_identical, killed_and_resumed

    text = HOPPER.format(n=200, steps=30000)
    sc = scene_from_toml_text(text, "hopper")
    x = opening_start.lattice_sites((0.0, 12.0, 24.0, 32.0), 200, 1.05 * RC, A, sc.walls)
    start = tmp_path / "start.h5"
    opening_start.write_start(str(start), x, (sc.system.lx, sc.system.ly))
    text += f"[initial]\nfile = \"{start}\"\n"
    resumed, reference = killed_and_resumed(tmp_path, text, 10000)
    with RunFile(reference) as run:
        assert run.group_attrs("/granmd/counters")["exited"] > 50
    assert_identical(resumed, reference)


HOPPER = """\
[system]
n_particles = {n}
lx = 24.0
ly = 40.0
initial_ke = 0.0
[friction]
enabled = true
[gravity]
g = 1.0
[hopper]
enabled = true
half_angle = 45.0
outlet = 5.0
wall_friction = 0.5
[run]
steps = {steps}
checkpoint_every = 1000
[output]
path = "out.h5"
steps_per_display = 1000
observables_every = 100
"""


# --- bad input ---------------------------------------------------------------------------------
BOX = "[system]\nlx = 20.0\nly = 30.0\n"
SINK = "[[sinks]]\nregion = [0.0, 0.0, 20.0, 1.0]\n"
SOURCE = "[[sources]]\nregion = [1.0, 25.0, 19.0, 29.0]\n"
BAD = [
    (SINK, "[[sinks]] without [[sources]]: the output holds a fixed number of grains"),
    (SOURCE, "[[sources]] without [[sinks]]"),
    (SINK.replace("\n[", "\n[") + "source = 2\n" + SOURCE,
     "sinks[0]: source = 2, but there is 1 [[sources]] (counted from 0)"),
    ("[[sinks]]\nregion = [0.0, 1.0, 20.0, 1.0]\n" + SOURCE,
     "sinks[0]: region = [0.0, 1.0, 20.0, 1.0]: a rectangle [x0, y0, x1, y1] needs x1 > x0 and "
     "y1 > y0 (this one has zero area)"),
    ("[[sinks]]\ncenter = [5.0, 5.0]\nradius = 0.0\n" + SOURCE,
     "sinks[0]: radius = 0: a sink of zero area"),
    (SINK + "[[sources]]\nregion = [1.0, 25.0, 19.0, 31.0]\n",
     "sources[0] spans [1, 25, 19, 31], outside the box [0, 0, 20, 30]"),
    ("[[sinks]]\ncenter = [0.5, 5.0]\nradius = 1.0\n" + SOURCE,
     "sinks[0] spans [-0.5, 4, 1.5, 6], outside the box [0, 0, 20, 30]"),
    (SINK + "[[sources]]\nregion = [1.0, 25.0, 19.0, 25.5]\n"
     "[[walls]]\nfrom = [0.0, 25.2]\nto = [20.0, 25.2]\n",
     "sources[0]: no grain fits in region = [1, 25, 19, 25.5] (0 grains of diameter 1.122σ at "
     "least a radius from every wall)"),
    ("[silo]\nenabled = true\n" + SINK + SOURCE,
     "[[sinks]] cannot be combined with silo.enabled = true"),
    (SINK + "sorce = 0\n" + SOURCE,
     "sinks[0]: unknown key 'sorce' (a sink's keys: region, center, radius, source, outlet)"),
    ("[hopper]\nenabled = true\n" + SINK + SOURCE,
     "hopper.enabled = true makes the walls, sink and source; the scene cannot also give "
     "[[sinks]] and [[sources]]"),
    ("[hopper]\nenabled = true\noutlet = 17.0\n", "hopper.outlet = 17 diameters (19.08σ) is not "
     "narrower than the container, system.lx = 20 less 1.122σ"),
    ("[hopper]\nenabled = true\nhalf_angle = 10.0\n", "the hopper's funnel reaches y = "),
    ("[silo]\nunclog = true\n" + SINK + SOURCE, "silo.unclog = true needs silo.enabled = true "
     "or a first [[sinks]] with an outlet = [x, y]"),
]


@pytest.mark.parametrize("extra, message", BAD, ids=[m[:40] for _, m in BAD])
def test_bad_openings_are_refused_in_one_line(extra, message):
    with pytest.raises(ConfigError) as err:
        scene_from_toml_text(BOX + extra, "scene.toml")
    text = str(err.value)
    assert message in text and "\n" not in text and text.startswith("scene.toml: ")


def test_a_bad_sink_exits_2_with_one_line_and_no_file(tmp_path):
    scene = tmp_path / "scene.toml"
    scene.write_text(BOX + SINK + "source = 1\n" + SOURCE + "[output]\npath = \"out.h5\"\n")
    r = subprocess.run([sys.executable, "-m", "granmd", "run", str(scene)], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "sinks[0]: source = 1" in r.stderr
    assert not (tmp_path / "out.h5").exists()


def test_a_hopper_scene_round_trips_through_its_stored_toml():
    """The scene written to a file holds [hopper] alone; read back, it makes the same walls,
    sink and source."""
    sc = scene_from_toml_text(HOPPER.format(n=10, steps=10), "hopper")
    again = scene_from_toml_text(sc.to_toml(), "again")
    assert "[[walls]]" not in sc.to_toml()
    assert (again.walls, again.sinks, again.sources) == (sc.walls, sc.sinks, sc.sources)
    assert len(sc.walls) == 5 and sc.sinks[0].outlet == [12.0, 2.0]


# --- the hopper study (granmd/analysis/hopper.py) ----------------------------------------------
def _fake(angle, outlet, w, err=0.01, sizes=(), obstacle=None):
    from types import SimpleNamespace

    from granmd.analysis.hopper import HopperFile

    flow = SimpleNamespace(flow_rate=w, flow_rate_err=err)
    clog = SimpleNamespace(sizes=np.asarray(sizes, np.int64))
    return HopperFile(angle, outlet, obstacle, SimpleNamespace(flow=flow, clogging=clog))


def test_the_hopper_study_fits_beverloo_per_angle_and_pools_avalanches_per_obstacle():
    """Flow rates made by W = C(D − k)^{3/2} with C = 0.9, k = 1.2 at θ = 30° and C = 0.6,
    k = 0.8 at 60° (two 'seeds' each, ±1 % apart): each angle's fit gets its own C and k back to
    the seeds' scatter (1e-2), the seeds' mean and standard error are the table's; the avalanches
    of the files of one obstacle are pooled (mean of the union, std/√n)."""
    from granmd.analysis.hopper import HopperStudy

    files = []
    for angle, c, k in ((30.0, 0.9, 1.2), (60.0, 0.6, 0.8)):
        for d in (4.0, 5.0, 6.0, 8.0):
            w = c * (d - k) ** 1.5
            files += [_fake(angle, d, 1.01 * w), _fake(angle, d, 0.99 * w)]
    files += [_fake(90.0, 3.0, 2.0, sizes=[3, 5]), _fake(90.0, 3.0, 2.0, sizes=[4]),
              _fake(90.0, 3.0, 2.0, sizes=[30, 50], obstacle=(2.0, 1.0))]
    study = HopperStudy(files).compute()
    for angle, c, k in ((30.0, 0.9, 1.2), (60.0, 0.6, 0.8)):
        fit = study.flow.fits[angle]
        assert fit.C == pytest.approx(c, rel=1e-2) and fit.k == pytest.approx(k, abs=2e-2)
        d, n, w, e = study.flow.table[angle][0]
        assert (d, n) == (4.0, 2) and w == pytest.approx(c * (4.0 - k) ** 1.5)
        assert e == pytest.approx(np.std([1.01, 0.99], ddof=1) * w / math.sqrt(2))
    assert 90.0 not in study.flow.fits  # one outlet: no fit
    (none, ob) = study.clogging.table[3.0]
    assert none[:4] == (None, 2, 3, 4.0) and none[4] == pytest.approx(1.0 / math.sqrt(3))
    assert ob[0] == (2.0, 1.0) and ob[3] == 40.0
    assert "θ = 30°" in study.text() and "obstacle h = 2" in study.text()


def test_the_start_script_places_the_grains_inside_the_hopper_and_refuses_too_many(tmp_path,
                                                                                 capsys):
    """scripts/opening_start.py on configs/hopper.toml: every grain inside the hopper (above its
    funnel), its radius from every wall, no pair closer than the largest diameter (its lattice);
    asked for more grains than fit, one line naming how many do, exit 2, no file."""
    import h5py

    from granmd.config import load_scene
    from granmd.config.hopper import inside_hopper
    from granmd.config.openings import largest_size

    out = tmp_path / "start.h5"
    args = [str(ROOT / "configs" / "hopper.toml"), "--region", "0", "0", "30", "50",
            "--spacing", "1.0", "--set", "hopper.half_angle=30", "--out", str(out)]
    assert opening_start.main(args) == 0
    sc = load_scene(ROOT / "configs" / "hopper.toml", ["hopper.half_angle=30"])
    d = sc.cutoff * largest_size(sc)
    with h5py.File(out) as f:
        x = f["/particles/all/position/value"][-1]
        assert f["/particles/all/diameter"].shape == (450,)
    assert all(inside_hopper(sc, p) for p in x)
    assert min(distance_to_wall(w, p) for w in sc.walls for p in x) >= 0.5 * d
    gaps = np.hypot(*(x[:, None] - x[None]).transpose(2, 0, 1))
    assert gaps[np.triu_indices(len(x), 1)].min() >= d * (1 - 1e-12)
    capsys.readouterr()
    assert opening_start.main(args[:-1] + [str(tmp_path / "no.h5"), "--set",
                                           "system.n_particles=900"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "grains fit in the region" in err
    assert not (tmp_path / "no.h5").exists()


def test_a_sweep_over_a_hoppers_outlet_gets_a_beverloo_fit_per_angle():
    """granmd/studies/sweep/table.py: the points of a grid over hopper.half_angle ×
    hopper.outlet × run.seed are grouped by the angle, the seeds of an outlet averaged, and W(D)
    fitted per angle (W made by C(D − k)^{3/2}: C and k come back)."""
    import pandas as pd

    from granmd.studies.sweep.table import beverloo_fits

    keys = ["hopper.half_angle", "hopper.outlet", "run.seed"]
    rows = []
    for angle, c, k in ((30.0, 1.4, 0.9), (60.0, 1.3, 1.5)):
        for d in (5.0, 6.0, 7.0, 8.0):
            for seed, f in ((1, 1.01), (2, 0.99)):
                rows.append({"hopper.half_angle": angle, "hopper.outlet": d, "run.seed": seed,
                             "action": "ran", "silo.flow_rate": f * c * (d - k) ** 1.5,
                             "silo.flow_rate_err": 0.01})
    fits = beverloo_fits(pd.DataFrame(rows), keys)
    assert [g.group for g in fits] == [{"hopper.half_angle": 30.0}, {"hopper.half_angle": 60.0}]
    for g, (c, k) in zip(fits, ((1.4, 0.9), (1.3, 1.5))):
        assert g.fit["C"] == pytest.approx(c, rel=1e-2) and g.fit["k"] == pytest.approx(k, abs=3e-2)
        assert list(g.table["seeds"]) == [2, 2, 2, 2]


@pytest.mark.slow  # (a kernel of its own: ~1 min to compile)
def test_unclogging_blasts_the_grains_near_the_sinks_outlet():
    """silo.unclog with a [hopper] (granmd/effects/unclog.py): a flat floor with an outlet of
    1.2 diameters between the walls' points (one grain at a time, often none); after each
    unclog_after = 0.5 τ without an exit a blast kicks exactly the grains whose centres are within
    unclog_radius·d of the sink's outlet (L_x/2, y_o) — read from the frame of the blast's step,
    taken before the kick moved them (the kick changes velocities only)."""
    text = (HOPPER.format(n=80, steps=3000).replace("half_angle = 45.0", "half_angle = 90.0")
            .replace("outlet = 5.0", "outlet = 1.2").replace("checkpoint_every = 1000\n", "")
            .replace("steps_per_display = 1000", "steps_per_display = 1")
            + "[silo]\nunclog = true\nunclog_after = 0.5\nunclog_radius = 3.0\n")
    sc = scene_from_toml_text(text, "clogged")
    x = opening_start.lattice_sites((0.0, 2.6, 24.0, 20.0), 80, 1.05 * RC, A, sc.walls)
    sim = Simulation(sc, initial=InitialState(x, np.zeros_like(x), "file"))
    sim.start()
    frames, events = {}, []

    def take(batch):
        for step, pos in zip(batch.frames[0], batch.frames[2]):
            frames[int(step)] = pos
        events.append(batch.events)

    sim.run_until(3000, sink=take)
    ev = np.concatenate(events)
    kicked = ev[ev[:, 3] == 1]  # the unclog log (the exit log is 0)
    assert len(np.unique(kicked[:, 0])) >= 4
    outlet, r = np.array([12.0, 2.0]), 3.0 * RC
    for step in np.unique(kicked[:, 0]):
        pos = frames[int(step)]
        near = set(np.flatnonzero(np.hypot(*(pos - outlet).T) <= r))
        assert set(kicked[kicked[:, 0] == step, 1].astype(int)) == near
