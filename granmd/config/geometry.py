"""The sections of the box's boundaries and geometry: ``[shear]`` (Lees–Edwards boundaries),
``[gravity]`` (a tilted field, for chutes) and ``[[walls]]``, an array of tables, each a segment
or a circle with its own friction and motion (granmd/effects/geometry_walls.py;
docs/geometry.md)."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from granmd.errors import ConfigError

#: At most this many walls: each cell of the walls' grid holds the walls near it as the bits of
#: one float64 (exact up to 2⁵³).
MAX_WALLS = 48


def _key(default, description, *, unit="", **constraints):
    return Field(default, description=description, json_schema_extra={"seed": None, "unit": unit},
                 **constraints)


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False,
                              populate_by_name=True)


class Gravity(_Table):
    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=True, strict=True,
                              allow_inf_nan=False)

    g: float = _key(0.0, "gravitational acceleration of a scene without a silo (0: none; a silo "
                         "has silo.gravity)", unit="σ/τ²", ge=0.0, le=1e6)
    angle: float = _key(0.0, "tilt θ of gravity from −y toward +x: g(sin θ, −cos θ), a chute "
                             "inclined by θ in a box periodic in x (downhill along +x)",
                        unit="degrees", ge=0.0, le=90.0)


class Shear(_Table):
    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=True, strict=True,
                              allow_inf_nan=False)

    enabled: bool = _key(False, "simple shear of the periodic box through Lees–Edwards "
                                "boundaries: the images above and below move at ±rate·Ly along "
                                "x (LAMMPS fix deform xy erate … remap v; see "
                                "granmd/effects/shear.py)")
    rate: float = _key(0.01, "shear rate γ̇ = du_x/dy", unit="1/τ", ge=0.0, le=1e4)
    pressure: float = _key(0.0, "imposed pressure: the box height follows the measured P_yy "
                                "toward it (0: the box keeps its size)", unit="ε/σ²", ge=0.0,
                           le=1e12)
    pressure_time: float = _key(10.0, "relaxation time of the box height toward the imposed "
                                      "pressure", unit="τ", gt=0.0, le=1e12)
    start: Literal["rest", "ramp"] = _key(
        "ramp", "initial velocities: as drawn (rest), or with the linear profile "
                "u_x = rate·(y − Ly/2) added (ramp, LAMMPS velocity ramp)")


Point = list[float]


class Oscillation(_Table):
    amplitude: float = Field(gt=0.0, le=1e6)
    frequency: float = Field(gt=0.0, le=1e6)
    direction: Point = Field(min_length=2, max_length=2)


class RoughBase(_Table):
    """Silbert's rough base on a segment: a row of frozen grains of diameter ``diameter``
    (units of r_c, as the grains' sizes) with their centres on the segment, ``spacing`` apart
    (σ, as the segment's ends), the first at ``from`` (granmd/effects/rough_base.py)."""

    diameter: float = Field(gt=0.0, le=100.0)
    spacing: float = Field(gt=0.0, le=1e6)


class Wall(_Table):
    """One wall: a segment (``from``, ``to``) or a circle (``center``, ``radius``, the grains
    ``inside`` or outside), its friction μ_w, its rolling resistance μ_r,w (``rolling_friction``,
    default the grains' ``friction.rolling_mu``; granmd/effects/wall_rolling.py) and at most one
    motion."""

    start: Point | None = Field(None, alias="from", min_length=2, max_length=2)
    to: Point | None = Field(None, min_length=2, max_length=2)
    center: Point | None = Field(None, min_length=2, max_length=2)
    radius: float | None = Field(None, le=1e6)
    inside: bool = True
    friction: float = Field(0.0, ge=0.0, le=1e3)
    rolling_friction: float | None = Field(None, ge=0.0, le=1e3)
    velocity: Point | None = Field(None, min_length=2, max_length=2)
    angular_velocity: float | None = Field(None, ge=-1e6, le=1e6)
    pivot: Point | None = Field(None, min_length=2, max_length=2)
    oscillate: Oscillation | None = None
    rough_base: RoughBase | None = None

    @model_validator(mode="after")
    def _shape_and_motion(self):
        segment = self.start is not None or self.to is not None
        circle = self.center is not None or self.radius is not None
        if segment and circle:
            raise ValueError("a wall is a segment (from, to) or a circle (center, radius), "
                             "not both")
        if not segment and not circle:
            raise ValueError("a wall needs from and to (a segment) or center and radius (a "
                             "circle)")
        if segment:
            if self.start is None or self.to is None:
                raise ValueError("a segment needs both from and to")
            if math.dist(self.start, self.to) <= 1e-9 * max(1.0, *map(abs, self.start)):
                raise ValueError(f"a segment of zero length (from = to = {self.start})")
            length = math.dist(self.start, self.to)
            if self.rough_base is not None and self.rough_base.spacing > length:
                raise ValueError(f"rough_base.spacing = {self.rough_base.spacing:g} is longer "
                                 f"than the segment ({length:.6g} σ): a base of one bump")
        else:
            if self.rough_base is not None:
                raise ValueError("rough_base is a row of grains along a segment, not a circle")
            if self.center is None or self.radius is None:
                raise ValueError("a circle needs both center and radius")
            if self.radius <= 0.0:
                raise ValueError(f"radius = {self.radius:g}: a circle's radius must be > 0")
        motions = [k for k in ("velocity", "angular_velocity", "oscillate")
                   if getattr(self, k) is not None]
        if len(motions) > 1:
            raise ValueError(f"one motion a wall: {' and '.join(motions)} both given")
        if self.pivot is not None and self.angular_velocity is None:
            raise ValueError("pivot is the centre of angular_velocity, which is not given")
        if self.oscillate is not None and math.hypot(*self.oscillate.direction) == 0.0:
            raise ValueError("oscillate.direction = [0, 0] has no direction")
        return self

    @property
    def kind(self) -> str:
        return "segment" if self.start is not None else "circle"

    @property
    def motion(self) -> str:
        for k, name in (("velocity", "velocity"), ("angular_velocity", "rotation"),
                        ("oscillate", "oscillation")):
            if getattr(self, k) is not None:
                return name
        return "fixed"

    @property
    def pivot_point(self) -> tuple[float, float]:
        """The centre of the rotation: ``pivot``, else the circle's centre or the segment's
        middle."""
        if self.pivot is not None:
            return tuple(self.pivot)
        if self.kind == "circle":
            return tuple(self.center)
        return (0.5 * (self.start[0] + self.to[0]), 0.5 * (self.start[1] + self.to[1]))

    def table(self) -> dict:
        """The wall as its TOML table (the keys given, ``from`` spelled as in the file)."""
        return self.model_dump(by_alias=True, exclude_none=True)

    def top_speed(self) -> float:
        """The largest speed of the wall's points (σ/τ): what moves the wall between steps."""
        if self.velocity is not None:
            return math.hypot(*self.velocity)
        if self.oscillate is not None:
            return 2.0 * math.pi * self.oscillate.frequency * self.oscillate.amplitude
        if self.angular_velocity is not None:
            px, py = self.pivot_point
            if self.kind == "circle":  # the circle as a set moves with its centre
                return abs(self.angular_velocity) * math.dist(self.center, (px, py))
            return abs(self.angular_velocity) * max(math.dist(self.start, (px, py)),
                                                    math.dist(self.to, (px, py)))
        return 0.0


def validate_walls(body, where: str) -> tuple[Wall, ...]:
    """The ``[[walls]]`` array of tables validated; a refusal is one line naming the wall
    (``walls[k]``, counted from 0) and the key."""
    if not isinstance(body, (list, tuple)) or not all(isinstance(t, (dict, Wall)) for t in body):
        raise ConfigError(f"{where}: 'walls' must be an array of tables [[walls]]")
    if len(body) > MAX_WALLS:
        raise ConfigError(f"{where}: {len(body)} [[walls]]: at most {MAX_WALLS}")
    out = []
    for k, table in enumerate(body):
        if isinstance(table, Wall):
            out.append(table)
            continue
        try:
            out.append(Wall.model_validate(table))
        except ValidationError as err:
            raise ConfigError(f"{where}: walls[{k}]{_wall_message(err, table)}") from None
    return tuple(out)


def _wall_message(err: ValidationError, table: dict) -> str:
    errors = err.errors()
    first = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = [str(p) for p in first["loc"]]
    if first["type"] == "extra_forbidden":
        known = [f.alias or n for n, f in Wall.model_fields.items()]
        if len(loc) > 1:
            known = list((RoughBase if loc[0] == "rough_base" else Oscillation).model_fields)
        return (f": unknown key '{'.'.join(loc)}' (a wall's keys: {', '.join(known)})")
    if not loc:
        return f": {first['msg'].removeprefix('Value error, ')}"
    key = ".".join(loc[:2] if loc[0] in ("oscillate", "rough_base") else loc[:1])
    value = table.get(loc[0])
    if len(loc) > 1 and isinstance(value, dict):
        value = value.get(loc[1])
    reason = first["msg"].removeprefix("Value error, ")
    return f": {key} = {value!r}: {reason}"


def wall_partners(walls) -> list[tuple[int, int]]:
    """For each wall, the index of the other segment that shares its ``from`` and its ``to``
    end (−1: a free end, or a circle); a vertex shared by more than two segments is refused
    (raises ValueError naming them)."""
    ends = []
    for k, w in enumerate(walls):
        if w.kind == "segment":
            ends += [(k, 0, tuple(w.start)), (k, 1, tuple(w.to))]
    out = [[-1, -1] for _ in walls]
    for k, e, p in ends:
        scale = 1e-9 * max(1.0, abs(p[0]), abs(p[1]))
        same = [(j, f) for j, f, q in ends if j != k and math.dist(p, q) <= scale]
        if len(same) > 1:
            raise ValueError(f"the point {list(p)} is an end of walls "
                             f"{sorted({k} | {j for j, _ in same})}: at most two segments may "
                             f"meet at a corner")
        if same:
            out[k][e] = same[0][0]
    return [tuple(o) for o in out]


def check_walls(scene, where: str) -> None:
    """The walls against each other and the box: corners of at most two segments, rough bases
    that can be built (granmd/effects/rough_base.py), a wall's rolling resistance (its
    ``rolling_friction`` needs the grains' rolling resistance: k_r and γ_r); one line naming what
    is wrong."""
    from granmd.effects.rough_base import check_rough_bases

    try:
        wall_partners(scene.walls)
    except ValueError as err:
        raise ConfigError(f"{where}: [[walls]]: {err}") from None
    check_rough_bases(scene, where)
    rolling = scene.friction.enabled and scene.friction.rolling_mu > 0.0
    for k, w in enumerate(scene.walls):
        if w.rolling_friction is not None and not rolling:
            raise ConfigError(f"{where}: walls[{k}]: rolling_friction = {w.rolling_friction:g} "
                              f"needs the grains' rolling resistance (friction.enabled = true, "
                              f"friction.rolling_mu > 0: its k_r and γ_r)")
