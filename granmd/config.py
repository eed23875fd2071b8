"""The scene file: a TOML document validated by pydantic models, one model per section.

Every key carries its seed name (the 2005 program's input label), its unit and its allowed
range in the field metadata; ``granmd config`` and the key table of the docs are printed from here.
Errors become one :class:`~granmd.errors.ConfigError` line naming file, key, value and range.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from granmd.errors import ConfigError

TWO_SIXTH = 2.0 ** (1.0 / 6.0)
#: Explicit pairwise damping is stable while dt·λ_max ≤ 2, λ_max ≤ 2γ·z (Gershgorin bound on
#: the damping matrix of a grain with z contacts); z = 6 in a close-packed 2D layer gives
#: γ·dt ≤ 1/6.
MAX_GAMMA_DT = 1.0 / 6.0


def _key(default, description, *, seed=None, unit="", **constraints):
    extra = {"seed": seed, "unit": unit}
    return Field(default, description=description, json_schema_extra=extra, **constraints)


#: Largest step count, stride or interval: 10¹³ steps of a 64-grain scene take years, and every
#: step number stays exact in the kernel's float64 parameters (2⁵³ ≈ 9·10¹⁵) and in HDF5 int64.
MAX_STEPS = 10**13
#: Longest value quoted back in an error line.
MAX_QUOTED = 60


class _Section(BaseModel):
    """Strict types: a TOML file has them, so ``true`` is no number, ``"64"`` and ``64.0`` are no
    integer and ``"yes"`` is no boolean; an integer is still a number (``lx = 20``). NaN and
    infinities are refused for every number."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=True, strict=True,
                              allow_inf_nan=False)


class System(_Section):
    n_particles: int = _key(64, "number of grains", seed="Number of Particles", ge=2, le=10_000_000)
    lx: float = _key(20.0, "box width", seed="Lx", unit="σ", gt=0.0, le=1e6)
    ly: float = _key(20.0, "box height", seed="Ly", unit="σ", gt=0.0, le=1e6)
    initial_ke: float = _key(10.0, "initial kinetic energy per particle",
                             seed="initial kinetic energy per particle", unit="ε", ge=0.0, le=1e8)
    cutoff_factor: float = _key(1.0, "cutoff r_c = cutoff_factor·2^(1/6)σ; r_c is the grain diameter",
                                seed="CutOff Factor / 2^(1/6)", ge=0.5, le=5.0)


class Kicks(_Section):
    enabled: bool = _key(False, "give one random grain a new Maxwellian velocity every step",
                         seed="Give Random Kicks?")
    desired_ke: float = _key(5.0, "mean kinetic energy of a kicked grain (velocity variance per axis)",
                             seed="Desired KE per particle", unit="ε", ge=0.0, le=1e8)


class Dynamics(_Section):
    damping: float = _key(100.0, "pair damping γ between touching grains (0 turns damping off)",
                          seed="Damping Factor", unit="(mε)^(1/2)/σ", ge=0.0, le=1e8)
    dt: float = _key(0.001, "time step", seed="dt", unit="τ", gt=0.0, le=0.1)
    adaptive: bool = _key(False, "limit each step so no grain moves more than max_move and no pair "
                                 "closes faster than the potential is resolved")
    max_move: float = _key(0.01, "adaptive step: largest displacement of a grain in one step",
                           unit="σ", gt=0.0, le=0.5)


class Neighbors(_Section):
    interval: int = _key(10, "rebuild the neighbour list every this many steps "
                             "(and whenever a grain moved more than half the skin)",
                         seed="Find Neighbor Time (steps)", unit="steps", ge=1, le=1_000_000)
    radius_factor: float = _key(1.3, "neighbour-list radius in units of r_c (skin 0.3·r_c)",
                                ge=1.0, le=10.0)
    sort_from: int = _key(1024, "from this N on, the grains are reordered in memory by cell at "
                                 "every list build, for locality (the output keeps the original "
                                 "order); 0: never", ge=0, le=10_000_000)


class Silo(_Section):
    enabled: bool = _key(False, "closed box with gravity and an aperture in the floor; grains that "
                                "leave are fed back at the top", seed="Silo Set-Up?")
    aperture: float = _key(5.0, "width of the aperture centred in the floor", seed="Aperture Size",
                           unit="grain diameters", gt=0.0, le=1e6)
    gravity: float = _key(1.0, "gravitational acceleration along −y (silo scenes only)",
                          unit="σ/τ²", ge=0.0, le=1e6)


class Safeguards(_Section):
    close_cutoff: bool = _key(False, "a pair closer than close_distance on both axes feels no force",
                              seed="Have Close CutOff?")
    temperature_reduction: bool = _key(False, "a grain with KE above ke_factor·initial_ke is slowed "
                                              "to KE initial_ke", seed="Artificial Temperature Reduction?")
    slow_time_down: bool = _key(False, "the step is dt/slow_factor while any pair is closer than "
                                       "close_distance on both axes", seed="Slow Time Down?")
    close_distance: float = _key(0.15, "near-overlap distance on each axis", unit="σ", gt=0.0, le=1.0)
    ke_factor: float = _key(1000.0, "temperature reduction threshold, in units of initial_ke",
                            gt=1.0, le=1e12)
    slow_factor: float = _key(100.0, "slow time down: the step is divided by this", gt=1.0, le=1e6)


class Output(_Section):
    path: str = _key("out.h5", "output HDF5 file (H5MD layout)", min_length=1)
    steps_per_display: int = _key(1, "write positions and velocities every this many steps",
                                  seed="steps per display", unit="steps", ge=1, le=MAX_STEPS)
    observables_every: int = _key(1, "write temperature, energies and counters (and fill the "
                                     "velocity histograms) every this many steps", unit="steps", ge=1,
                                  le=MAX_STEPS)
    flush_every: int = _key(1000, "flush the file every this many position frames (and at the end)",
                            unit="frames", ge=1, le=MAX_STEPS)


class Run(_Section):
    steps: int = _key(68000, "number of steps", unit="steps", ge=0, le=MAX_STEPS)
    seed: int = _key(1, "random seed (initial state and kicks)", ge=0, le=2**63 - 1)
    stop_temperature_fraction: float = _key(0.0, "stop when T ≤ this fraction of the initial T "
                                                 "(0: never)", ge=0.0, lt=1.0)
    threads: int = _key(1, "threads of the force and neighbour kernels (0: all cores)", ge=0, le=1024)
    checkpoint_every: int = _key(0, "also write a resumable checkpoint into the output file every this "
                                    "many steps (0: only by wall time)", unit="steps", ge=0,
                                 le=MAX_STEPS)
    checkpoint_wall: float = _key(600.0, "write a resumable checkpoint at least this often in "
                                         "wall-clock time (0: only by steps)", unit="s", ge=0.0,
                                  le=1e9)
    max_wall: float = _key(0.0, "pause with a checkpoint before this much wall-clock time has passed "
                                "since the start (exit 0, status paused; --resume goes on; 0: no "
                                "limit)", unit="s", ge=0.0, le=1e9)


class Guards(_Section):
    ke_jump_factor: float = _key(100.0, "stop the run (exit 3) when the kinetic energy grows by more "
                                        "than this factor between two recorded steps (observations or frames; checked "
                                        "before the step is recorded; 0: off)",
                                 ge=0.0, le=1e300)
    collision_resolution: float = _key(
        0.7, "refuse a fixed dt whose ω·dt exceeds this at the closest approach of the hardest "
             "collision the scene can expect (checked at the start unless dynamics.adaptive; "
             "0: off; see granmd/resolution.py)", ge=0.0, le=2.0)


class Initial(_Section):
    file: str = _key("", "start from the last frame of this H5MD file (empty: random start)")
    relax: bool = _key(False, "before the run, relax the initial positions by FIRE energy "
                              "minimisation of the pair potential alone (no damping, gravity or "
                              "kicks; silo walls kept) until no grain feels more than 1e-3 ε/σ; "
                              "the velocities stay as drawn or read; see granmd/relax.py")


class Scene(BaseModel):
    """A whole scene: every section with its defaults."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    system: System = System()
    kicks: Kicks = Kicks()
    dynamics: Dynamics = Dynamics()
    neighbors: Neighbors = Neighbors()
    silo: Silo = Silo()
    safeguards: Safeguards = Safeguards()
    output: Output = Output()
    run: Run = Run()
    guards: Guards = Guards()
    initial: Initial = Initial()

    # Derived numbers used throughout.
    @property
    def cutoff(self) -> float:
        """r_c = cutoff_factor·2^(1/6)σ, also the grain diameter."""
        return self.system.cutoff_factor * TWO_SIXTH

    @property
    def area_fraction(self) -> float:
        s = self.system
        return s.n_particles * math.pi * (self.cutoff / 2.0) ** 2 / (s.lx * s.ly)

    def flat(self) -> dict[str, Any]:
        """``{"section.key": value}`` for every key, in the documented order."""
        return {f"{sec}.{k}": v for sec, model in self for k, v in model.model_dump().items()}

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.model_dump())


SECTIONS: dict[str, type[_Section]] = {
    name: field.annotation for name, field in Scene.model_fields.items()
}


def all_keys() -> list[str]:
    return [f"{sec}.{k}" for sec, model in SECTIONS.items() for k in model.model_fields]


def key_info(key: str) -> dict[str, Any]:
    """Description, seed name, unit, default and allowed range of ``section.key``."""
    sec, name = key.split(".", 1)
    field = SECTIONS[sec].model_fields[name]
    extra = field.json_schema_extra or {}
    bounds = []
    for meta in field.metadata:
        for attr, sym in (("ge", "≥"), ("gt", ">"), ("le", "≤"), ("lt", "<")):
            val = getattr(meta, attr, None)
            if val is not None:
                bounds.append(f"{sym} {val:g}" if isinstance(val, (int, float)) else f"{sym} {val}")
    ann = field.annotation
    kind = {bool: "true/false", int: "integer", float: "number", str: "text"}.get(ann, str(ann))
    if any(getattr(meta, "min_length", None) for meta in field.metadata):
        kind = "non-empty " + kind
    allowed = kind + (" " + ", ".join(bounds) if bounds else "")
    return {"key": key, "description": field.description, "seed": extra.get("seed"),
            "unit": extra.get("unit", ""), "default": field.default, "allowed": allowed}


def _closest(name: str, candidates) -> str:
    match = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.5)
    return f" (did you mean '{match[0]}'?)" if match else ""


#: What a TOML document nested beyond the reader's recursion limit is told.
TOO_DEEP = ("nested too deeply (arrays or tables inside each other, more levels than the TOML "
            "reader follows); a scene is [section] tables of plain values")


def _parse_value(text: str, item: str, source: str) -> Any:
    """A ``--set`` value as TOML would read it; bare words are strings."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ConfigError(f"{source} {_quoted(item)}: {TOO_DEEP}") from None


def apply_overrides(data: dict, overrides: list[str], source: str = "--set") -> dict:
    """Apply ``section.key=value`` overrides to the raw TOML dict."""
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"{source} {_quoted(item)}: expected section.key=value")
        key, text = item.split("=", 1)
        key = key.strip()
        if key.count(".") != 1:
            raise ConfigError(f"{source} {_quoted(item)}: key must be section.key"
                              f"{_closest(key, all_keys())}")
        sec, name = key.split(".")
        data.setdefault(sec, {})
        if not isinstance(data[sec], dict):
            raise ConfigError(f"{source} {_quoted(item)}: [{sec}] is not a section")
        data[sec][name] = _parse_value(text.strip(), item, source)
    return data


def _check_unknown(data: dict, where: str) -> None:
    for sec, body in data.items():
        if sec not in SECTIONS:
            raise ConfigError(f"{where}: unknown section [{sec}]{_closest(sec, SECTIONS)}")
        if not isinstance(body, dict):
            raise ConfigError(f"{where}: '{sec}' must be a section [{sec}], not a value")
        fields = SECTIONS[sec].model_fields
        for name in body:
            if name not in fields:
                full = [f"{sec}.{k}" for k in fields] + all_keys()
                raise ConfigError(f"{where}: unknown key '{sec}.{name}'"
                                  f"{_closest(f'{sec}.{name}', full)}")


#: What a key of each type expects, and what a TOML value of each type is called.
_EXPECTED = {bool: "true or false", int: "an integer", float: "a number", str: "text in quotes"}
_TYPE_ERRORS = {"bool_type", "int_type", "float_type", "string_type"}


def _toml_kind(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return f"a float (write {int(value)})" if value.is_integer() else "a float"
    if isinstance(value, str):
        return "text"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return f"a {type(value).__name__} (a TOML date or time)"


def _quoted(value: Any) -> str:
    """``repr(value)`` (booleans as TOML writes them), cut to MAX_QUOTED characters (a huge
    value stays a short line)."""
    try:
        text = str(value).lower() if isinstance(value, bool) else repr(value)
    except RecursionError:
        text = "[[…]]"
    return text if len(text) <= MAX_QUOTED else text[:MAX_QUOTED - 1] + "…"


def _validation_message(err: ValidationError, data: dict, where: str, overridden=()) -> str:
    first = err.errors()[0]
    loc = [str(p) for p in first["loc"]]
    key = ".".join(loc)
    value = first.get("input")
    source = " (from --set)" if key in overridden else ""
    known = len(loc) == 2 and loc[0] in SECTIONS and loc[1] in SECTIONS[loc[0]].model_fields
    allowed = f"; allowed: {key_info(key)['allowed']}" if known else ""
    reason = first["msg"]
    if known and first["type"] in _TYPE_ERRORS:
        ann = SECTIONS[loc[0]].model_fields[loc[1]].annotation
        if ann is float and isinstance(value, int) and not isinstance(value, bool):
            reason = "beyond the range of a double-precision number"
        else:
            reason = f"expected {_EXPECTED[ann]}, not {_toml_kind(value)}"
    elif first["type"] == "finite_number":
        reason = "expected a finite number"
    elif first["type"] == "string_too_short":
        reason = "must not be empty"
    return f"{where}: {key} = {_quoted(value)}{source}: {reason}{allowed}"


def _round_down(x: float, digits: int = 3) -> str:
    """x rounded down to ``digits`` significant digits, so the value named passes the check."""
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return f"{math.floor(x / scale) * scale:.{digits}g}"


def cross_check(scene: Scene, where: str) -> None:
    """Checks that involve several keys; each failure names the keys and a value that would do."""
    s, d, n = scene.system, scene.dynamics, scene.neighbors
    for name, side in (("lx", s.lx), ("ly", s.ly)):
        if side < scene.cutoff:
            raise ConfigError(
                f"{where}: system.{name} = {side:g} cannot hold one grain: the box side must be "
                f"at least the grain diameter r_c = {scene.cutoff:.4g}σ")
    phi = scene.area_fraction
    if not scene.initial.file:
        from granmd.scene import lattice_spacing

        margin = 0.5 * scene.cutoff if scene.silo.enabled else 0.0
        spacing = lattice_spacing(s.n_particles, s.lx, s.ly, margin, not scene.silo.enabled)[0]
        if spacing < scene.cutoff:
            raise ConfigError(
                f"{where}: the grains do not fit: area fraction N·π(r_c/2)²/(Lx·Ly) = {phi:.3f}; "
                f"the densest start lattice of {s.n_particles} grains in {s.lx:g} × {s.ly:g} has "
                f"spacing {spacing:.4g} < r_c = {scene.cutoff:.4g}; enlarge system.lx/system.ly "
                f"or lower system.n_particles")
    gdt = d.damping * d.dt
    if gdt > MAX_GAMMA_DT:
        raise ConfigError(
            f"{where}: dynamics.damping·dynamics.dt = {gdt:g} exceeds the explicit damping's stability "
            f"limit {MAX_GAMMA_DT:.4g}; use dynamics.dt ≤ {_round_down(MAX_GAMMA_DT / d.damping)}")
    r_list = n.radius_factor * scene.cutoff
    if not scene.silo.enabled and r_list > min(s.lx, s.ly) / 2.0:
        raise ConfigError(
            f"{where}: neighbour radius neighbors.radius_factor·r_c = {r_list:.4g} exceeds half the "
            f"smaller box side ({min(s.lx, s.ly) / 2:.4g}); minimum image needs it smaller")
    if scene.silo.enabled:
        width = scene.silo.aperture * scene.cutoff
        if width > s.lx:
            raise ConfigError(
                f"{where}: silo.aperture = {scene.silo.aperture:g} grain diameters is {width:.4g} σ, "
                f"wider than system.lx = {s.lx:g}; use silo.aperture ≤ {s.lx / scene.cutoff:.4g}")


def validate(data: dict, where: str, overridden=()) -> Scene:
    """Validate a raw dict (from TOML plus overrides) into a :class:`Scene`; a refused value of a
    key in ``overridden`` is named as coming from ``--set``."""
    _check_unknown(data, where)
    try:
        scene = Scene.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_validation_message(err, data, where, overridden)) from None
    cross_check(scene, where)
    return scene


def read_toml(path: str | Path, kind: str, error: type[Exception]) -> dict:
    """The TOML document at ``path``; a missing file or bad TOML raises ``error`` in one line."""
    p = Path(path)
    if p.is_dir():
        raise error(f"{path}: is a directory, not a {kind}")
    if not p.is_file():
        raise error(f"{path}: no such {kind}")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{path}: not valid TOML: not UTF-8 text ({err.reason} at byte "
                    f"{err.start})") from None
    except OSError as err:
        raise error(f"{path}: cannot read the {kind}: {err.strerror}") from None
    return toml_document(text, str(path), error)


def toml_document(text: str, where: str, error: type[Exception] = ConfigError) -> dict:
    """``text`` parsed as TOML; bad TOML raises ``error`` in one line naming ``where``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise error(f"{where}: not valid TOML: {err}") from None
    except RecursionError:
        raise error(f"{where}: not valid TOML: {TOO_DEEP}") from None


def load_scene(path: str | Path | None, overrides: list[str] = ()) -> Scene:
    """Read a TOML scene file (or the defaults when ``path`` is None) and apply overrides."""
    where = "defaults" if path is None else str(path)
    data = {} if path is None else read_toml(path, "scene file", ConfigError)
    apply_overrides(data, list(overrides))
    keys = {item.split("=", 1)[0].strip() for item in overrides if "=" in item}
    return validate(data, where, keys)


def scene_from_toml_text(text: str, where: str) -> Scene:
    return validate(toml_document(text, where), where)


def default_scene_toml() -> str:
    """The complete default scene with one comment per key: what ``granmd config`` prints."""
    lines = ["# granmd scene: every key with its default. Reduced units m = σ = ε = 1.", ""]
    for sec, model in SECTIONS.items():
        lines.append(f"[{sec}]")
        for name in model.model_fields:
            info = key_info(f"{sec}.{name}")
            seed = f" [seed: {info['seed']}]" if info["seed"] else ""
            unit = f" ({info['unit']})" if info["unit"] else ""
            lines.append(f"# {info['description']}{unit}; {info['allowed']}{seed}")
            import tomli_w

            lines.append(tomli_w.dumps({name: info["default"]}).strip())
        lines.append("")
    return "\n".join(lines)


def keys_markdown() -> str:
    """The table of every key (``granmd config --markdown``; docs/generated/keys.md)."""
    rows = ["| key | seed input | default | unit | allowed | meaning |", "|---|---|---|---|---|---|"]
    for key in all_keys():
        i = key_info(key)
        default = repr(i["default"]) if isinstance(i["default"], str) else str(i["default"]).lower() \
            if isinstance(i["default"], bool) else f"{i['default']}"
        rows.append(f"| `{key}` | {i['seed'] or ''} | {default} | {i['unit']} | {i['allowed']} | "
                    f"{i['description']} |")
    return "\n".join(rows)

