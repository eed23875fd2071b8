"""Plots labelled and scaled for what they show: a frame's corner T is granmd's (mass-weighted)
T, a film's speed scale is not set by a hot start, the temperature map's scale is not taken by
a few outliers, an empty panel says "no data", the silo panel names what silo_count counts, and
an outlet fit at its bound says so."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from conftest import run_scene, scene  # noqa: E402


@pytest.mark.slow
def test_the_frame_corner_t_is_the_runs_temperature(tmp_path):
    """A bidisperse gas (masses (d/r_c)²): the frame's T equals the temperature observable at
    the same step to round-off; the unweighted ½⟨|v|²⟩ does not."""
    from granmd.analysis.frame_picture import frame_temperature
    from granmd.io.reader import RunFile

    path = tmp_path / "mix.h5"
    assert run_scene(scene("grains.dispersity='bidisperse'", "run.steps=200",
                           "output.steps_per_display=100", path=path)).status == "complete"
    with RunFile(path) as run:
        t, step, _, v = run.frame(run.n_frames - 1)
        obs = run.observable("temperature")
        want = float(obs.value[list(obs.step).index(step)])
        masses = run.masses()
        assert masses.min() < masses.max()
        assert frame_temperature(v, masses) == pytest.approx(want, rel=1e-12)
        assert abs(0.5 * np.mean(np.sum(v**2, axis=1)) - want) > 1e-3 * want


class _Film:
    """Frames of a hot start (speeds 100) then a cold flow (speeds ≈ 1)."""

    def __init__(self, hot=3, cold=97, n=200):
        gen = np.random.default_rng(1)
        self.v = [gen.normal(0, 100 if k < hot else 1, (n, 2)) for k in range(hot + cold)]

    def frames(self, indices):
        for k in indices:
            yield 0.0, 0, None, self.v[int(k)]


def test_a_hot_start_does_not_set_the_films_speed_scale():
    from granmd.analysis.frame_picture import film_speed_scale

    film = _Film()
    scale = film_speed_scale(film, np.arange(100))
    assert 2.0 < scale < 5.0  # the cold frames' 99th percentile of |v| (Rayleigh, σ = 1: 3.03)


def test_the_temperature_map_is_clipped_to_its_nodes_percentiles():
    from granmd.analysis.field_maps import clipped_range

    values = np.full((40, 40), 0.2)
    values[:, :] += np.linspace(0, 0.1, 40)
    values[0, :3] = 50.0  # three hot re-fed grains' nodes
    values[5, 5] = np.nan
    lo, hi = clipped_range(values)
    assert 0.2 <= lo < hi <= 0.31
    assert clipped_range(np.full(3, np.nan)) is None


def test_an_empty_panel_says_no_data():
    from types import SimpleNamespace

    from granmd.analysis.histograms import Histogram
    from granmd.analysis.plots import draw_component

    empty = Histogram(np.zeros(10), np.linspace(-1, 1, 11), 0, 0, 0)
    fig, ax = plt.subplots()
    draw_component(ax, SimpleNamespace(histograms={"vx": empty}, fits={}), "vx")
    assert not ax.axison
    assert [t.get_text() for t in ax.texts] == ["no data: the vx histogram is empty"]
    plt.close(fig)


def test_the_silo_panel_says_what_silo_count_counts(small_runs):
    from granmd.analysis.plots import draw_silo
    from granmd.analysis.report import analyse_file
    from granmd.io.reader import RunFile

    analysis = analyse_file(small_runs["silo"])
    fig, ax = plt.subplots()
    with RunFile(small_runs["silo"]) as run:
        draw_silo(ax, analysis, run)
    labels = ax.get_legend_handles_labels()[1]
    assert labels[0].startswith("silo_count = −(grains drained)")
    assert "grains in the silo" not in " ".join(labels)
    plt.close(fig)
