"""The openings of a box: ``[[sinks]]`` and ``[[sources]]``, arrays of tables
(granmd/effects/sinks.py; docs/geometry_openings.md).

A sink is a region — a rectangle ``region = [x0, y0, x1, y1]`` or a circle ``center``,
``radius`` — and names a source (``source = k``, counted from 0, default 0); a grain whose
centre enters the sink is fed back at a free spot of that source's rectangle ``region``, with
its velocity kept or set to the source's ``velocity``. The output file holds a fixed number of
grains (H5MD, one row per grain in every frame), so a sink always re-feeds: there is no removal
without a source, and a scene with sinks but no ``[[sources]]`` is refused.
"""

from __future__ import annotations

import math

from pydantic import Field, ValidationError, model_validator

from granmd.config.geometry import Point, _Table
from granmd.config.hopper import with_hopper  # noqa: F401  (validate's step after the tables)
from granmd.errors import ConfigError

#: At most this many sinks and this many sources (each has its run-time numbers in ``prm``).
MAX_OPENINGS = 8

Rectangle = list[float]


class Sink(_Table):
    """One sink: a rectangle (``region``) or a circle (``center``, ``radius``) and the index of
    the source that re-feeds it; ``outlet``, the centre of the opening it drains (where
    ``silo.unclog``'s blast is centred, granmd/effects/unclog.py)."""

    region: Rectangle | None = Field(None, min_length=4, max_length=4)
    center: Point | None = Field(None, min_length=2, max_length=2)
    radius: float | None = Field(None, le=1e6)
    source: int = Field(0, ge=0)
    outlet: Point | None = Field(None, min_length=2, max_length=2)

    @model_validator(mode="after")
    def _shape(self):
        circle = self.center is not None or self.radius is not None
        if self.region is not None and circle:
            raise ValueError("a sink is a rectangle (region) or a circle (center, radius), "
                             "not both")
        if self.region is None and not circle:
            raise ValueError("a sink needs region = [x0, y0, x1, y1] or center and radius")
        if self.region is not None:
            _check_rectangle(self.region)
        elif self.center is None or self.radius is None:
            raise ValueError("a circular sink needs both center and radius")
        elif self.radius <= 0.0:
            raise ValueError(f"radius = {self.radius:g}: a sink of zero area")
        return self

    @property
    def kind(self) -> str:
        return "rectangle" if self.region is not None else "circle"

    def bounds(self) -> tuple[float, float, float, float]:
        """The sink's bounding rectangle (x0, y0, x1, y1)."""
        if self.region is not None:
            return tuple(self.region)
        (cx, cy), r = self.center, self.radius
        return (cx - r, cy - r, cx + r, cy + r)

    def table(self) -> dict:
        return self.model_dump(exclude_none=True)


class Source(_Table):
    """One source: the rectangle ``region`` where re-fed grains are put, and the velocity they
    leave it with (absent: each keeps its own)."""

    region: Rectangle = Field(min_length=4, max_length=4)
    velocity: Point | None = Field(None, min_length=2, max_length=2)

    @model_validator(mode="after")
    def _shape(self):
        _check_rectangle(self.region)
        return self

    def table(self) -> dict:
        return self.model_dump(exclude_none=True)


def _check_rectangle(r) -> None:
    x0, y0, x1, y1 = r
    if not (x1 > x0 and y1 > y0):
        raise ValueError(f"region = {list(r)}: a rectangle [x0, y0, x1, y1] needs x1 > x0 and "
                         f"y1 > y0 (this one has zero area)")


def validate_openings(body, key: str, model) -> tuple:
    """The ``[[sinks]]`` or ``[[sources]]`` array of tables validated; a refusal is one line
    naming the table (``sinks[k]``, counted from 0) and the key."""
    if not isinstance(body, (list, tuple)) or not all(isinstance(t, (dict, model)) for t in body):
        raise ConfigError(f"'{key}' must be an array of tables [[{key}]]")
    if len(body) > MAX_OPENINGS:
        raise ConfigError(f"{len(body)} [[{key}]]: at most {MAX_OPENINGS}")
    out = []
    for k, table in enumerate(body):
        if isinstance(table, model):
            out.append(table)
            continue
        try:
            out.append(model.model_validate(table))
        except ValidationError as err:
            first = err.errors()[0]
            loc = [str(p) for p in first["loc"]]
            reason = first["msg"].removeprefix("Value error, ")
            if first["type"] == "extra_forbidden":
                raise ConfigError(f"{key}[{k}]: unknown key '{loc[0]}' (a {key[:-1]}'s keys: "
                                  f"{', '.join(model.model_fields)})") from None
            where = f"{loc[0]} = {table.get(loc[0])!r}: " if loc else ""
            raise ConfigError(f"{key}[{k}]: {where}{reason}") from None
    return tuple(out)


def pop_tables(data: dict, where: str) -> dict:
    """The arrays of tables ``walls``, ``sinks`` and ``sources`` taken out of the raw scene
    ``data`` and validated."""
    from granmd.config.geometry import validate_walls

    out = {"walls": validate_walls(data.pop("walls"), where) if "walls" in data else ()}
    for key, model in (("sinks", Sink), ("sources", Source)):
        if key in data:
            try:
                out[key] = validate_openings(data.pop(key), key, model)
            except ConfigError as err:
                raise ConfigError(f"{where}: {err}") from None
    return out


def grains_that_fit(region, diameter: float, radius: float, walls) -> int:
    """How many grains of ``diameter`` a source ``region`` holds at once: the sites of a square
    lattice of that spacing in the rectangle whose distance from every wall is at least
    ``radius`` (a lower bound of what the random re-feed can find; 0: none fits)."""
    x0, y0, x1, y1 = region
    nx = int(math.floor((x1 - x0) / diameter)) + 1
    ny = int(math.floor((y1 - y0) / diameter)) + 1
    count = 0
    for a in range(nx):
        for b in range(ny):
            p = (x0 + a * diameter, y0 + b * diameter)
            if p[0] <= x1 and p[1] <= y1 and all(distance_to_wall(w, p) >= radius
                                                  for w in walls):
                count += 1
    return count


def distance_to_wall(wall, p) -> float:
    """Distance from the point ``p`` to a wall's points at t = 0 (a segment, or a circle's
    line)."""
    if wall.kind == "circle":
        return abs(math.dist(wall.center, p) - wall.radius)
    (ax, ay), (bx, by) = wall.start, wall.to
    ex, ey = bx - ax, by - ay
    t = min(max(((p[0] - ax) * ex + (p[1] - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
    return math.dist((ax + t * ex, ay + t * ey), p)


def largest_size(scene) -> float:
    """The largest d/r_c the size distribution can give (lognormal: 4 standard deviations of
    ln d above its mean, as ``Scene.smallest_size`` below it)."""
    g = scene.grains
    if g.dispersity == "bidisperse":
        return max(1.0, g.size_ratio) if 0.0 < g.small_fraction < 1.0 else (
            1.0 if g.small_fraction == 1.0 else g.size_ratio)
    if g.dispersity == "uniform":
        return g.max
    if g.dispersity == "lognormal":
        s = math.sqrt(math.log1p(g.spread**2))
        return math.exp(-0.5 * s * s + 4.0 * s)
    return 1.0


def openings_checks(scene, where: str) -> None:
    """``[[sinks]]`` and ``[[sources]]`` against the rest of the scene: every sink names a
    source that exists, every region lies in the box, a grain fits in every source; no sinks
    with a silo (its aperture re-feeds) or a sheared box; no sink without a source."""
    sinks, sources = scene.sinks, scene.sources
    if not sinks and not sources:
        return
    if not sinks:
        raise ConfigError(f"{where}: [[sources]] without [[sinks]]: a source re-feeds the "
                          f"grains a sink takes")
    if not sources:
        raise ConfigError(f"{where}: [[sinks]] without [[sources]]: the output holds a fixed "
                          f"number of grains, so a sink re-feeds them at a source (removal "
                          f"without re-feed is not supported); add a [[sources]] region")
    for key, on in (("silo.enabled", scene.silo.enabled), ("shear.enabled", scene.shear.enabled)):
        if on:
            raise ConfigError(f"{where}: [[sinks]] cannot be combined with {key} = true (a "
                              f"silo's aperture is its own sink)")
    lx, ly = scene.system.lx, scene.system.ly
    for key, items in (("sinks", sinks), ("sources", sources)):
        for k, item in enumerate(items):
            x0, y0, x1, y1 = item.bounds() if key == "sinks" else item.region
            if x0 < 0.0 or y0 < 0.0 or x1 > lx or y1 > ly:
                raise ConfigError(f"{where}: {key}[{k}] spans [{x0:g}, {y0:g}, {x1:g}, {y1:g}], "
                                  f"outside the box [0, 0, {lx:g}, {ly:g}]")
    for k, sink in enumerate(sinks):
        if sink.source >= len(sources):
            raise ConfigError(f"{where}: sinks[{k}]: source = {sink.source}, but there "
                              f"{'is' if len(sources) == 1 else 'are'} {len(sources)} "
                              f"[[sources]] (counted from 0)")
    d_max = scene.cutoff * largest_size(scene)
    for k, src in enumerate(sources):
        fit = grains_that_fit(src.region, d_max, 0.5 * d_max, scene.walls)
        if fit == 0:
            x0, y0, x1, y1 = src.region
            raise ConfigError(f"{where}: sources[{k}]: no grain fits in region = "
                              f"[{x0:g}, {y0:g}, {x1:g}, {y1:g}] (0 grains of diameter "
                              f"{d_max:.4g}σ at least a radius from every wall); enlarge it or "
                              f"move it away from the walls")
