"""Parameter sweeps: the sweep file and :func:`run_sweep_file` (``granmd sweep SWEEP.toml``).

A sweep file names a base scene and the points to run::

    base = "silo.toml"                 # scene file, relative to the sweep file
    [set]                              # optional: overrides for every point
    "system.lx" = 60.0
    [grid]                             # the product of the lists, first key slowest ...
    "silo.aperture" = [3, 4, 5, 6, 8]
    "run.seed" = [1, 2, 3]

    [[points]]                         # ... or an explicit list of points instead of [grid]
    "silo.aperture" = 3
    "run.seed" = 1

Keys are scene keys ``section.key``, quoted (``"silo.aperture"``) or as TOML dotted keys
(``silo.aperture``). Each point is the base scene with the ``[set]`` values and its own values
applied, written to ``DIR/<name>.h5`` where the name is made of the point's own values, e.g.
``aperture-3_seed-1.h5`` (the bare key when it is unique among the point keys, else the full one).

Errors in the sweep file itself stop the sweep before anything runs; a point whose scene does
not validate is reported with its error and the other points run (see :mod:`granmd.studies.sweep.cluster`).
"""

from __future__ import annotations

import difflib
import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from granmd.config import read_toml
from granmd.errors import InputFileError

SWEEP_KEYS = ("base", "set", "grid", "points")


def _toml_value(value) -> str:
    """``value`` as the TOML text ``--set`` parses back to the same value."""
    import tomli_w

    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def _did_you_mean(key: str) -> str:
    from granmd.config import all_keys

    match = difflib.get_close_matches(key, all_keys(), n=1, cutoff=0.5)
    return f" (did you mean '{match[0]}'?)" if match else ""


def _flatten(table: dict, where: str) -> dict:
    """``{"silo": {"aperture": v}}`` and ``{"silo.aperture": v}`` both become the second."""
    from granmd.config import all_keys

    flat = {}
    for key, value in table.items():
        if isinstance(value, dict) and "." not in key:
            items = {f"{key}.{k}": v for k, v in value.items()}
        else:
            items = {key: value}
        for full, v in items.items():
            if full not in all_keys():
                raise InputFileError(f"{where}: unknown scene key '{full}'{_did_you_mean(full)}")
            if full == "output.path":
                raise InputFileError(f"{where}: 'output.path' is set by the sweep "
                                     f"(DIR/<point name>.h5); choose DIR with --out")
            if isinstance(v, dict):
                raise InputFileError(f"{where}: '{full}' must be a value, not a table")
            flat[full] = v
    return flat


def _format_value(value) -> str:
    """A value as it appears in a file name: 3, 2.5, 1e-05, true, ..."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        short = format(value, "g")
        return short if math.isfinite(value) and float(short) == value else repr(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "_", str(value))


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its own values (the grid's), its file name and all its overrides."""

    values: dict
    name: str
    overrides: tuple[str, ...]

    @property
    def file_name(self) -> str:
        return f"{self.name}.h5"


@dataclass
class SweepFile:
    """A parsed sweep file: the base scene, the fixed overrides and the points."""

    path: Path
    base: Path
    fixed: dict = field(default_factory=dict)
    points: list[Point] = field(default_factory=list)

    @property
    def keys(self) -> list[str]:
        """The point keys in the order of first appearance (the table's first columns)."""
        seen: dict[str, None] = {}
        for p in self.points:
            seen.update(dict.fromkeys(p.values))
        return list(seen)

    @classmethod
    def load(cls, path) -> "SweepFile":
        path = Path(path)
        where = str(path)
        data = read_toml(path, "sweep file", InputFileError)
        unknown = [k for k in data if k not in SWEEP_KEYS]
        if unknown:
            raise InputFileError(f"{where}: unknown entry '{unknown[0]}'; a sweep file has "
                                 f"base, [set], [grid] or [[points]]")
        if not isinstance(data.get("base"), str) or not data["base"]:
            raise InputFileError(f"{where}: 'base' must name the base scene file, "
                                 f"e.g. base = \"silo.toml\" (relative to the sweep file)")
        base = path.parent / data["base"]
        if not base.is_file():
            raise InputFileError(f"{where}: base = {data['base']!r}: no such scene file ({base})")
        fixed = data.get("set", {})
        if not isinstance(fixed, dict):
            raise InputFileError(f"{where}: 'set' must be a table [set] of scene keys and values")
        fixed = _flatten(fixed, f"{where}: [set]")
        if ("grid" in data) == ("points" in data):
            raise InputFileError(f"{where}: give either a [grid] of lists or a list of "
                                 f"[[points]], {'not both' if 'grid' in data else 'none is given'}")
        if "grid" in data:
            value_sets = _grid_points(data["grid"], where)
        else:
            value_sets = _explicit_points(data["points"], where)
        overlap = sorted(set(fixed) & {k for v in value_sets for k in v})
        if overlap:
            raise InputFileError(f"{where}: '{overlap[0]}' is both in [set] and in the points")
        sweep = cls(path, base, fixed, [])
        sweep.points = _named(value_sets, fixed, where)
        return sweep


def _grid_points(grid, where: str) -> list[dict]:
    if not isinstance(grid, dict) or not grid:
        raise InputFileError(f"{where}: [grid] must list at least one scene key with its values")
    grid = _flatten(grid, f"{where}: [grid]")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise InputFileError(f"{where}: [grid] '{key}' must be a non-empty list of values, "
                                 f"e.g. [3, 4, 5]; a single value goes into [set]")
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*grid.values())]


def _explicit_points(points, where: str) -> list[dict]:
    if not isinstance(points, list) or not points or not all(isinstance(p, dict) for p in points):
        raise InputFileError(f"{where}: 'points' must be a list of tables [[points]], each with "
                             f"scene keys and values")
    out = []
    for i, p in enumerate(points, 1):
        if not p:
            raise InputFileError(f"{where}: [[points]] number {i} is empty")
        out.append(_flatten(p, f"{where}: [[points]] number {i}"))
    return out


def _named(value_sets: list[dict], fixed: dict, where: str) -> list[Point]:
    keys = list(dict.fromkeys(k for v in value_sets for k in v))
    bare = [k.split(".", 1)[1] for k in keys]
    label = {k: (b if bare.count(b) == 1 else k) for k, b in zip(keys, bare)}
    points, seen = [], {}
    for values in value_sets:
        name = "_".join(f"{label[k]}-{_format_value(values[k])}" for k in keys if k in values)
        if name in seen:
            raise InputFileError(f"{where}: two points have the same values ({name}); "
                                 f"each point must differ")
        seen[name] = values
        overrides = tuple(f"{k}={_toml_value(v)}" for k, v in {**fixed, **values}.items())
        points.append(Point(values, name, overrides))
    return points


def run_sweep_file(sweep_file, out_dir=None, scheduler: str | None = None,
                   workers: int | None = None, echo=print):
    """Run every point of ``sweep_file`` into ``out_dir`` (default: the sweep file's name, in
    the current directory) and tabulate and fit the results; returns the
    :class:`~granmd.studies.sweep.cluster.SweepReport` (its ``exit_code`` is the worst point's).

    ``scheduler`` is a Dask scheduler's address or scheduler file; without it a local cluster of
    ``workers`` processes (default: one per core) runs the points."""
    from granmd.studies.sweep.cluster import run_sweep

    if scheduler is not None and workers is not None:
        raise InputFileError("--workers sizes the local cluster; with --scheduler the workers "
                             "are the ones attached to that scheduler")
    spec = SweepFile.load(sweep_file)
    out_dir = Path(out_dir) if out_dir is not None else Path(Path(sweep_file).stem)
    return run_sweep(spec, out_dir, scheduler=scheduler, workers=workers, echo=echo)
