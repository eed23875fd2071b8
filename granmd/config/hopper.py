"""``[hopper]``: a hopper (or a flat-bottomed silo) of walls made from a few numbers, so that a
sweep can vary its angle, outlet and obstacle like any scene key (docs/geometry_hopper.md).

With ``enabled = true`` the scene's ``[[walls]]``, ``[[sinks]]`` and ``[[sources]]`` are made
from the box (L_x, L_y), the grain diameter d (r_c; a mixture's largest), the unit of
lengths u (the grain diameter; a mixture's number-mean diameter ⟨d⟩, as ``silo.aperture``'s)
the keys below. The container keeps m = d/2 from the box's edges, so that a grain pressed
against one side wall never meets, through the periodic boundary, one pressed against the
other (nor a grain under the ceiling one in the sink):

- two inclined segments, the funnel, at the half-angle θ from the vertical, from the outlet's
  ends (L_x/2 ∓ D·u/2, y_o) up to the side walls x = m and x = L_x − m, which they meet at
  y_t = y_o + (L_x/2 − m − D·u/2)/tan θ (θ = 90°: a flat floor at y_o, the silo);
- the side walls from y_t up to the ceiling y = L_y − m, and the ceiling;
- an obstacle (``obstacle_radius`` > 0): a circle wall of that radius (in u), grains outside,
  its centre ``obstacle_height`` (in u) above the outlet's centre (Zuriguel et al., Phys. Rev.
  Lett. 107, 278001 (2011));
- one sink, the whole width of the box below the outlet, [0, 0, L_x, y_o − d/2], whose outlet
  (the unclogging blast's centre) is (L_x/2, y_o);
- one source, the band [m + d, L_y − m − d − h_s, L_x − m − d, L_y − m − d] below the
  ceiling, h_s = ``source_height``.

Every wall has the friction ``wall_friction``. D is the width between the walls' points (as
the frictional silo's ``silo.aperture``, the gap between its rims; the frictionless silo's
counts the gap for the centres its walls reflect, a diameter narrower). The scene file then holds no [[walls]],
[[sinks]] or [[sources]] of its own (refused), and the scene written to the output holds the
[hopper] section alone (the walls are made again from it).
"""

from __future__ import annotations

import math

from granmd.config.base import _key, _Section
from granmd.errors import ConfigError


class Hopper(_Section):
    enabled: bool = _key(False, "make [[walls]], a [[sinks]] below the outlet and a "
                                "[[sources]] below the ceiling from the keys of [hopper] (see "
                                "granmd/config/hopper.py)")
    half_angle: float = _key(90.0, "hopper: half-angle θ of the funnel from the vertical (90: a "
                                   "flat floor)", unit="degrees", gt=0.0, le=90.0)
    outlet: float = _key(6.0, "hopper: width D of the outlet between the walls' points (a grain's "
                              "centre passes through D − 1; a mixture: in mean diameters ⟨d⟩)",
                         unit="grain diameters", gt=1.0, le=1e6)
    outlet_height: float = _key(2.0, "hopper: height y_o of the outlet above the box's bottom "
                                     "(the sink is below it)", unit="σ", gt=0.0, le=1e6)
    source_height: float = _key(4.0, "hopper: height of the source band below the ceiling",
                                unit="σ", gt=0.0, le=1e6)
    wall_friction: float = _key(0.0, "hopper: friction coefficient μ_w of every wall", ge=0.0,
                                le=1e3)
    obstacle_radius: float = _key(0.0, "hopper: radius of a circular obstacle above the outlet "
                                       "(0: none)", unit="grain diameters", ge=0.0, le=1e6)
    obstacle_height: float = _key(3.0, "hopper: height of the obstacle's centre above the "
                                       "outlet's centre", unit="grain diameters", gt=0.0,
                                  le=1e6)


def hopper_tables(scene, where: str) -> dict:
    """The ``walls``, ``sinks`` and ``sources`` (raw tables) of ``scene.hopper``; a geometry that
    does not fit the box is refused in one line."""
    from granmd.config.openings import largest_size

    h, lx, ly = scene.hopper, scene.system.lx, scene.system.ly
    d = scene.cutoff * largest_size(scene)
    unit = scene.cutoff * scene.mean_size  # (the silo's aperture unit: ⟨d⟩ for a mixture)
    half = 0.5 * h.outlet * unit
    yo = h.outlet_height
    m = 0.5 * d
    if half >= 0.5 * lx - m:
        raise ConfigError(f"{where}: hopper.outlet = {h.outlet:g} diameters ({2 * half:.4g}σ) is "
                          f"not narrower than the container, system.lx = {lx:g} less {2 * m:.4g}σ")
    if yo <= 0.5 * d:
        raise ConfigError(f"{where}: hopper.outlet_height = {yo:g} leaves no room for the sink "
                          f"below the outlet: it needs > d/2 = {0.5 * d:.4g}σ")
    theta = math.radians(h.half_angle)
    yt = yo if h.half_angle == 90.0 else yo + (0.5 * lx - m - half) / math.tan(theta)
    top = ly - m
    src_lo = top - d - h.source_height
    if yt >= src_lo - d:
        raise ConfigError(f"{where}: the hopper's funnel reaches y = {yt:.4g}σ (half_angle "
                          f"{h.half_angle:g}°, outlet at {yo:g}σ), not below its source band "
                          f"[{src_lo:.4g}, {top - d:.4g}]σ; raise system.ly above "
                          f"{yt + 2 * d + m + h.source_height:.4g} or the half-angle")
    mu = h.wall_friction
    c = 0.5 * lx

    def segment(p, q):
        return {"from": [float(p[0]), float(p[1])], "to": [float(q[0]), float(q[1])],
                "friction": mu}

    left, right = m, lx - m
    walls = [segment((left, yt), (c - half, yo)), segment((c + half, yo), (right, yt)),
             segment((left, yt), (left, top)), segment((right, yt), (right, top)),
             segment((left, top), (right, top))]
    if h.obstacle_radius > 0.0:
        r, y_ob = h.obstacle_radius * unit, yo + h.obstacle_height * unit
        if y_ob - r <= yo or y_ob + r >= src_lo:
            raise ConfigError(f"{where}: the hopper's obstacle spans y = [{y_ob - r:.4g}, "
                              f"{y_ob + r:.4g}]σ, not between the outlet ({yo:g}σ) and the "
                              f"source band ({src_lo:.4g}σ); change hopper.obstacle_height or "
                              f"hopper.obstacle_radius")
        walls.append({"center": [c, y_ob], "radius": r, "inside": False, "friction": mu})
    sinks = [{"region": [0.0, 0.0, float(lx), yo - 0.5 * d], "outlet": [c, yo]}]
    sources = [{"region": [m + d, src_lo, lx - m - d, top - d]}]
    return {"walls": walls, "sinks": sinks, "sources": sources}


def with_hopper(scene, where: str):
    """``scene`` with the walls, sink and source of its ``[hopper]`` (itself when it has
    none); explicit [[walls]], [[sinks]] or [[sources]] beside an enabled [hopper] are
    refused."""
    from granmd.config.geometry import validate_walls
    from granmd.config.openings import Sink, Source, validate_openings

    if not scene.hopper.enabled:
        return scene
    given = [f"[[{k}]]" for k in ("walls", "sinks", "sources") if getattr(scene, k)]
    if given:
        raise ConfigError(f"{where}: hopper.enabled = true makes the walls, sink and source; the "
                          f"scene cannot also give {' and '.join(given)}")
    tables = hopper_tables(scene, where)
    return scene.model_copy(update={
        "walls": validate_walls(tables["walls"], where),
        "sinks": validate_openings(tables["sinks"], "sinks", Sink),
        "sources": validate_openings(tables["sources"], "sources", Source)})


def inside_hopper(scene, p) -> bool:
    """Whether the point ``p`` is inside the hopper of ``scene`` (above its funnel, between its
    side walls, below its ceiling): where a start may place a grain's centre."""
    h, lx = scene.hopper, scene.system.lx
    x, y = p
    from granmd.config.openings import largest_size

    m = 0.5 * scene.cutoff * largest_size(scene)
    off = abs(x - 0.5 * lx) - 0.5 * h.outlet * scene.cutoff * scene.mean_size
    floor = h.outlet_height
    if off > 0.0 and h.half_angle < 90.0:
        floor += off / math.tan(math.radians(h.half_angle))
    return m < x < lx - m and floor < y < scene.system.ly - m
