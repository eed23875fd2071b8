"""A fresh start around the ``[[walls]]`` (granmd/wall_room.py, granmd/insertion.py): every grain
clear of every wall, inside the inside circles and ``initial.region``, no pair closer than its
contact distance; the densest lattice when insertion cannot place them; a refusal that says how
many fit. Scenes without walls keep their start bit for bit (tests/test_golden.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granmd import rng
from granmd.config import scene_from_toml_text
from granmd.errors import ConfigError, InputFileError
from granmd.scene import initial_state
from granmd.wall_room import lattice_sites

RC = 2 ** (1 / 6)

DRUM = """
[system]
n_particles = {n}
lx = 40.0
ly = 40.0
[initial]
region = [{region}]
[gravity]
g = 1.0
[[walls]]
center = [20.0, 20.0]
radius = 18.0
angular_velocity = 0.1
[[walls]]
center = [20.0, 12.0]
radius = 2.0
inside = false
[[walls]]
from = [4.0, 26.0]
to = [36.0, 20.0]
"""

MIXTURE = """
[grains]
dispersity = "bidisperse"
size_ratio = 1.4
small_fraction = 0.5
"""


def drum(n=100, region="2.0, 2.0, 38.0, 19.0", extra=""):
    return scene_from_toml_text(DRUM.format(n=n, region=region) + extra, "test")


def clearances(x, radius):
    """Each grain's room from the three walls of DRUM, less its radius (≥ 0: clear)."""
    d_drum = 18.0 - np.hypot(x[:, 0] - 20.0, x[:, 1] - 20.0)
    d_post = np.hypot(x[:, 0] - 20.0, x[:, 1] - 12.0) - 2.0
    a, b = np.array([4.0, 26.0]), np.array([36.0, 20.0])
    t = np.clip((x - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    d_seg = np.hypot(*(x - (a + t[:, None] * (b - a))).T)
    return np.minimum(np.minimum(d_drum, d_post), d_seg) - radius


def closest_gap(x, size):
    """Smallest centre distance less the pair's contact distance (≥ 0: no overlap)."""
    d = np.hypot(*(x[:, None] - x[None]).transpose(2, 0, 1))
    contact = 0.5 * (size[:, None] + size[None]) * RC
    return (d - contact + np.eye(len(x)) * 1e9).min()


@pytest.mark.parametrize("extra", ["", MIXTURE])
def test_random_insertion_keeps_every_grain_clear_of_the_walls(extra):
    sc = drum(extra=extra)
    init = initial_state(sc, rng.new_state(3))
    size = init.sizes()
    assert init.placement == "random"
    assert clearances(init.x, 0.5 * RC * size).min() >= 0.0
    assert closest_gap(init.x, size) >= 0.0
    x0, y0, x1, y1 = sc.initial.region
    a = 0.5 * RC * size
    assert np.all((init.x[:, 0] >= x0 + a) & (init.x[:, 0] <= x1 - a))
    assert np.all((init.x[:, 1] >= y0 + a) & (init.x[:, 1] <= y1 - a))
    again = initial_state(sc, rng.new_state(3))
    assert np.array_equal(init.x, again.x)


def test_a_full_room_takes_the_lattice_and_one_more_grain_is_refused():
    room = len(lattice_sites(drum(), RC))
    sc = drum(n=room)
    init = initial_state(sc, rng.new_state(1))
    assert init.placement == "lattice"
    assert clearances(init.x, 0.5 * RC).min() >= -1e-12
    assert closest_gap(init.x, np.ones(room)) >= -1e-9
    with pytest.raises(ConfigError, match=rf"no room for {room + 1} grains between the walls: "
                                          rf"{room} of diameter 1.122 fit"):
        drum(n=room + 1)


def test_the_room_is_the_lattice_that_fits_inside_the_drum():
    """Without a region the room is the drum's: its area over a site's √3/2·d², less the ring
    the grains cannot reach and the post and the segment (within 10 %)."""
    sc = drum(region="")
    sites = lattice_sites(sc, RC)
    assert clearances(sites, 0.5 * RC).min() >= 0.0
    free = math.pi * (18.0 - 0.5 * RC) ** 2 - math.pi * (2.0 + 0.5 * RC) ** 2 - 32.6 * RC
    assert len(sites) == pytest.approx(free / (0.5 * math.sqrt(3.0) * RC * RC), rel=0.1)


@pytest.mark.parametrize("override, message", [
    ("region = [1.0, 2.0, 3.0]", r"give \[x0, y0, x1, y1\]"),
    ("region = [5.0, 2.0, 3.0, 9.0]", r"x0 < x1"),
    ("region = [1.0, 2.0, 30.0, 50.0]", r"is not inside the box \[0, 40\] × \[0, 40\]"),
    ("protocol = 'jam'", r"starts by insertion"),
])
def test_bad_regions_are_refused_in_one_line(override, message):
    text = DRUM.format(n=10, region="2.0, 2.0, 38.0, 19.0").replace(
        "region = [2.0, 2.0, 38.0, 19.0]", override)
    with pytest.raises(ConfigError, match=message) as err:
        scene_from_toml_text(text, "test")
    assert "\n" not in str(err.value)


def test_a_start_file_with_a_grain_outside_the_drum_is_refused(monkeypatch):
    """A file's grain beyond a circle that holds its grains inside: one line naming the grain
    and the wall (the file's reading itself is granmd/initial_file.py's, tested apart)."""
    import granmd.scene

    x = np.array([[20.0, 20.0], [20.0, 39.5]])
    monkeypatch.setattr(granmd.scene, "read_initial_file",
                        lambda scene: (x, np.zeros_like(x), {}))
    text = DRUM.format(n=2, region="").replace("region = []", "file = 'start.h5'")
    sc = scene_from_toml_text(text, "test")
    with pytest.raises(InputFileError, match=r"grain 1 at \(20, 39.5\) is outside walls\[0\] "
                                             r"\(a circle holding its grains inside\)"):
        initial_state(sc, rng.new_state(1))
