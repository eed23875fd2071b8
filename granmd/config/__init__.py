"""The scene file: a TOML document validated by pydantic models, one model per section.

Every key carries its seed name (the 2005 program's input label), its unit and its allowed
range in the field metadata; ``granmd config`` and the key table of the docs are printed from here.
Errors become one :class:`~granmd.errors.ConfigError` line naming file, key, value and range.
"""

from __future__ import annotations

import difflib
import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from granmd.config.messages import (_quoted, _round_down, _validation_message, all_keys,
                                    default_scene_toml, key_info, keys_markdown)
from granmd.config.sections import (MAX_GAMMA_DT, MAX_STEPS, SECTIONS, TWO_SIXTH, Contact,
                                    Dynamics, Grains, Guards, Initial, Kicks, Neighbors, Output, Run, Safeguards,
                                    Scene, Silo, System)
from granmd.config.start_checks import MAX_PACKED_AREA_FRACTION, start_checks  # noqa: F401
from granmd.errors import ConfigError

#: What other modules use of the configuration.
__all__ = ["MAX_GAMMA_DT", "MAX_STEPS", "SECTIONS", "TWO_SIXTH", "ConfigError", "Contact", "Dynamics",
           "Grains", "Guards", "Initial", "Kicks", "Neighbors", "Output", "Run", "Safeguards", "Scene",
           "Silo", "System", "all_keys", "apply_overrides", "cross_check", "default_scene_toml",
           "key_info", "keys_markdown", "load_scene", "read_toml", "scene_from_toml_text",
           "toml_document", "validate"]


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
        if sec not in SECTIONS:  # named here: the scene file is not to blame
            raise ConfigError(f"{source} {_quoted(item)}: unknown section [{sec}]"
                              f"{_closest(sec, SECTIONS)}")
        if name not in SECTIONS[sec].model_fields:
            full = [f"{sec}.{k}" for k in SECTIONS[sec].model_fields] + all_keys()
            raise ConfigError(f"{source} {_quoted(item)}: unknown key '{key}'"
                              f"{_closest(key, full)}")
        data.setdefault(sec, {})
        if not isinstance(data[sec], dict):
            raise ConfigError(f"{source} {_quoted(item)}: [{sec}] is not a section")
        data[sec][name] = _parse_value(text.strip(), item, source)
    return data


def _check_unknown(data: dict, where: str) -> None:
    for sec, body in data.items():
        if sec not in SECTIONS and not isinstance(body, dict):
            home = [f"[{s}]" for s, model in SECTIONS.items() if sec in model.model_fields]
            hint = f" ({sec} belongs in {' or '.join(home)})" if home else ""
            raise ConfigError(f"{where}: {_quoted(sec)} is outside any section: every key "
                              f"belongs in a [section]{hint}")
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


def cross_check(scene: Scene, where: str) -> None:
    """Checks that involve several keys; each failure names the keys and a value that would do."""
    s, d, n = scene.system, scene.dynamics, scene.neighbors
    for key, path in (("output.path", scene.output.path), ("initial.file", scene.initial.file)):
        if "\x00" in path:
            raise ConfigError(f"{where}: {key} = {_quoted(path)}: a file name cannot hold a NUL "
                              f"character")
    for name, side in (("lx", s.lx), ("ly", s.ly)):
        if side < scene.cutoff:
            raise ConfigError(
                f"{where}: system.{name} = {side:g} cannot hold one grain: the box side must be "
                f"at least the grain diameter r_c = {scene.cutoff:.4g}σ")
    g = scene.grains
    if g.dispersity == "uniform" and g.min > g.max:
        raise ConfigError(f"{where}: grains.min = {g.min:g} exceeds grains.max = {g.max:g}")
    largest = start_checks(scene, where)
    if scene.silo.wall_friction > 0.0 and not (scene.friction.enabled and scene.silo.enabled):
        raise ConfigError(
            f"{where}: silo.wall_friction = {scene.silo.wall_friction:g} needs "
            f"{'friction.enabled = true' if scene.silo.enabled else 'silo.enabled = true'} "
            f"(frictional walls act on rotating grains in a silo)")
    if scene.silo.unclog and not (scene.silo.enabled or (scene.sinks and scene.sinks[0].outlet)):
        raise ConfigError(f"{where}: silo.unclog = true needs silo.enabled = true or a first "
                          f"[[sinks]] with an outlet = [x, y] (the blast unclogs an outlet)")
    _contact_checks(scene, where)
    _shear_checks(scene, where)
    _geometry_checks(scene, where)
    if scene.output.contacts_every > 0:
        for what, on in (("shear.enabled = true", scene.shear.enabled),
                         ("[[walls]]", bool(scene.walls))):
            if on:
                raise ConfigError(f"{where}: output.contacts_every = "
                                  f"{scene.output.contacts_every} cannot be combined with {what} "
                                  f"yet (the contact tables hold the grains' pairs and the "
                                  f"silo's walls)")
    if d.restitution > 0.0:
        default = Dynamics.model_fields["damping"].default
        if d.damping != default:
            raise ConfigError(
                f"{where}: dynamics.restitution = {d.restitution:g} and dynamics.damping = "
                f"{d.damping:g} both set: give one (restitution chooses the damping γ)")
        if d.restitution_speed == 0.0 and s.initial_ke == 0.0 and scene.contact.model == "wca":
            raise ConfigError(
                f"{where}: dynamics.restitution = {d.restitution:g} needs an impact speed: set "
                f"dynamics.restitution_speed > 0 (system.initial_ke = 0 gives none)")
    gdt = d.damping * d.dt if d.restitution == 0.0 else 0.0
    if gdt > MAX_GAMMA_DT:
        raise ConfigError(
            f"{where}: dynamics.damping·dynamics.dt = {gdt:g} exceeds the explicit damping's stability "
            f"limit {MAX_GAMMA_DT:.4g}; use dynamics.dt ≤ {_round_down(MAX_GAMMA_DT / d.damping)}")
    from granmd.effects import pair_reach

    r_list = n.radius_factor * scene.cutoff + pair_reach(scene)
    if scene.sized:  # the largest pair's contact distance plus the skin
        r_list = (largest + n.radius_factor - 1.0) * scene.cutoff + pair_reach(scene)
    if not scene.silo.enabled and r_list > min(s.lx, s.ly) / 2.0:
        reach_note = (f", plus the {pair_reach(scene):.4g}σ reach of the pair terms beyond "
                      f"contact" if pair_reach(scene) > 0.0 else "")
        raise ConfigError(
            f"{where}: neighbour radius {r_list:.4g} (largest contact distance plus the skin "
            f"(neighbors.radius_factor − 1)·r_c{reach_note}) exceeds half the smaller box side "
            f"({min(s.lx, s.ly) / 2:.4g}); minimum image needs it smaller")
    if scene.shear.enabled and 3.0 * r_list > s.ly:
        raise ConfigError(
            f"{where}: shear.enabled = true needs system.ly ≥ 3 neighbour radii "
            f"({3.0 * r_list:.4g}σ; the images across the edge are looked up three cell rows "
            f"deep), not {s.ly:g}")
    if scene.silo.enabled:
        unit = scene.cutoff * scene.mean_size
        width = scene.silo.aperture * unit
        if width > s.lx:
            raise ConfigError(
                f"{where}: silo.aperture = {scene.silo.aperture:g} grain diameters is {width:.4g} σ, "
                f"wider than system.lx = {s.lx:g}; use silo.aperture ≤ {s.lx / unit:.4g}")


def _shear_checks(scene: Scene, where: str) -> None:
    """A sheared box (granmd/effects/shear.py): periodic, its images within reach of the list."""
    sh, s = scene.shear, scene.system
    if not sh.enabled:
        return
    for what, on in (("silo.enabled = true", scene.silo.enabled),
                     ("kicks.enabled = true", scene.kicks.enabled),
                     ("gravity.g > 0", scene.gravity.g > 0.0),
                     ("dynamics.adaptive = true", scene.dynamics.adaptive)):
        if on:
            raise ConfigError(f"{where}: shear.enabled = true cannot be combined with {what} (a "
                              f"sheared box is periodic, without walls, gravity, kicks or an "
                              f"adaptive step)")
    skin = (scene.neighbors.radius_factor - 1.0) * scene.cutoff
    per_step = sh.rate * s.ly * scene.dynamics.dt
    if per_step > 0.5 * skin:
        raise ConfigError(
            f"{where}: shear.rate = {sh.rate:g} moves the images by γ̇·Ly·dt = {per_step:.4g}σ a "
            f"step, more than half the neighbour skin {skin:.4g}σ; use shear.rate ≤ "
            f"{_round_down(0.5 * skin / (s.ly * scene.dynamics.dt))} or dynamics.dt ≤ "
            f"{_round_down(0.5 * skin / (sh.rate * s.ly))}")
    if sh.pressure > 0.0 and sh.pressure_time < 100.0 * scene.dynamics.dt:
        raise ConfigError(
            f"{where}: shear.pressure_time = {sh.pressure_time:g} is shorter than 100 steps: the "
            f"box would follow each step's noise; use shear.pressure_time ≥ "
            f"{100.0 * scene.dynamics.dt:.4g}")


def _geometry_checks(scene: Scene, where: str) -> None:
    """``[gravity]`` and ``[[walls]]`` (granmd/effects/geometry_walls.py) against the rest."""
    from granmd.config.geometry import check_walls

    if scene.gravity.g > 0.0 and scene.silo.enabled:
        raise ConfigError(f"{where}: gravity.g = {scene.gravity.g:g} with silo.enabled = true: "
                          f"a silo's gravity is silo.gravity")
    if not scene.walls:
        return
    for key, on in (("silo.enabled", scene.silo.enabled), ("shear.enabled", scene.shear.enabled),
                    ("initial.relax", scene.initial.relax)):
        if on:
            raise ConfigError(f"{where}: [[walls]] cannot be combined with {key} = true")
    check_walls(scene, where)  # (corners, rough bases: granmd/config/geometry.py)
    skin = (scene.neighbors.radius_factor - 1.0) * scene.cutoff
    dt = scene.dynamics.dt
    for k, w in enumerate(scene.walls):
        speed = w.top_speed()
        if speed * dt > 0.5 * skin:
            raise ConfigError(
                f"{where}: walls[{k}] moves its points at up to {speed:.4g} σ/τ, "
                f"{speed * dt:.4g} σ a step at dynamics.dt = {dt:g}, more than half the "
                f"neighbour skin {skin:.4g} σ; use dynamics.dt ≤ "
                f"{_round_down(0.5 * skin / speed)}")


def _contact_checks(scene: Scene, where: str) -> None:
    """The contact law's keys against each other and the step (granmd/contact_numbers.py)."""
    c, fr, d = scene.contact, scene.friction, scene.dynamics
    if c.model == "wca":
        for key, value, default in (("kn", c.kn, "auto"), ("limit_damping", c.limit_damping,
                                                            False)):
            if value != default:
                raise ConfigError(f"{where}: contact.{key} = {value!r} applies to the hooke and "
                                  f"hertz laws, not contact.model = \"wca\"")
    ad = scene.adhesion
    if ad.max_force > 0.0 and ad.stiffness <= 0.0:
        raise ConfigError(f"{where}: adhesion.max_force = {ad.max_force:g} needs "
                          f"adhesion.stiffness > 0 (the pull's range is max_force/stiffness)")
    if fr.model == "mindlin" and c.model != "hertz":
        raise ConfigError(f"{where}: friction.model = \"mindlin\" needs contact.model = "
                          f"\"hertz\" (its spring grows with the Hertz contact radius)")
    if fr.rolling_mu > 0.0 and not fr.enabled:
        raise ConfigError(f"{where}: friction.rolling_mu = {fr.rolling_mu:g} needs "
                          f"friction.enabled = true (rolling resistance acts on rotating grains)")
    if fr.rolling_mu > 0.0 and fr.rolling_kr <= 0.0:
        raise ConfigError(f"{where}: friction.rolling_mu = {fr.rolling_mu:g} needs "
                          f"friction.rolling_kr > 0 (the rolling spring)")
    if d.restitution == 1.0 and c.model == "wca":
        raise ConfigError(f"{where}: dynamics.restitution = 1 is the hooke and hertz laws' "
                          f"elastic limit; a WCA contact's e is below 1 at any γ (set "
                          f"dynamics.damping = 0 for no dashpot)")
    if c.model == "wca" or d.adaptive:
        return
    from granmd.contact_numbers import MIN_COLLISION_STEPS, shortest_collision_time

    t_c, how = shortest_collision_time(scene, scene.smallest_size, scene.lightest_mass)
    if t_c < MIN_COLLISION_STEPS * d.dt:
        raise ConfigError(
            f"{where}: the quickest collision of this {c.model} scene (its smallest, lightest "
            f"grains, {how}) lasts {t_c:.4g} τ, {t_c / d.dt:.3g} steps of dynamics.dt = "
            f"{d.dt:g}; it needs ≥ {MIN_COLLISION_STEPS}: set dynamics.dt ≤ "
            f"{_round_down(t_c / MIN_COLLISION_STEPS)} (or a softer contact.kn, a longer "
            f"contact.collision_time)")


def validate(data: dict, where: str, overridden=()) -> Scene:
    """Validate a raw dict (from TOML plus overrides) into a :class:`Scene`; a refused value of a
    key in ``overridden`` is named as coming from ``--set``."""
    from granmd.config.openings import openings_checks, pop_tables, with_hopper
    data = dict(data)  # (the arrays of tables [[walls]], [[sinks]], [[sources]] taken out)
    tables = pop_tables(data, where)
    _check_unknown(data, where)
    try:
        scene = with_hopper(Scene.model_validate({**data, **tables}), where)
    except ValidationError as err:
        raise ConfigError(_validation_message(err, data, where, overridden)) from None
    cross_check(scene, where)
    openings_checks(scene, where)
    return scene


def read_toml(path: str | Path, kind: str, error: type[Exception]) -> dict:
    """The TOML document at ``path``; a missing file or bad TOML raises ``error`` in one line."""
    p = Path(path)
    if p.is_dir():
        raise error(f"{path}: is a directory, not a {kind}")
    if not p.is_file():
        if p.exists():
            raise error(f"{path}: not a regular file, so no {kind}")
        raise error(f"{path}: no such {kind}")
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark some editors write is no error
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


def load_scene(path: str | Path | None, overrides: list[str] = (),
               values: dict | None = None) -> Scene:
    """Read a TOML scene file (or the defaults when ``path`` is None) and apply overrides:
    ``section.key=value`` texts (TOML values), then ``values`` (``{"section.key": value}``,
    taken as they are: a file name given on the command line is data, not TOML text)."""
    where = "defaults" if path is None else str(path)
    data = {} if path is None else read_toml(path, "scene file", ConfigError)
    apply_overrides(data, list(overrides))
    keys = {item.split("=", 1)[0].strip() for item in overrides if "=" in item}
    for key, value in (values or {}).items():
        sec, name = key.split(".")
        if not isinstance(data.setdefault(sec, {}), dict):
            raise ConfigError(f"{key}: [{sec}] is not a section")
        if isinstance(value, str):
            try:
                value.encode("utf-8")
            except UnicodeEncodeError:  # bytes of another encoding, from the command line
                raise ConfigError(f"{key} = {_quoted(value)} holds bytes that are not UTF-8: "
                                  f"the output file records its scene as text; choose a UTF-8 "
                                  f"name") from None
        data[sec][name] = value
        keys.add(key)
    return validate(data, where, keys)


def scene_from_toml_text(text: str, where: str) -> Scene:
    return validate(toml_document(text, where), where)
