"""What the scene's validation says: one line per refusal, and the printed documents (the
commented default scene, the key table)."""

from __future__ import annotations

import datetime
import math
from typing import Any, Literal, get_args, get_origin

from pydantic import ValidationError

from granmd.config.sections import SECTIONS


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
    kind = {bool: "true/false", int: "integer", float: "number", str: "text",
            float | str: '"auto" or a number'}.get(ann, str(ann))
    if get_origin(ann) is Literal:
        kind = "one of " + ", ".join(f'"{choice}"' for choice in get_args(ann))
    if any(getattr(meta, "min_length", None) for meta in field.metadata):
        kind = "non-empty " + kind
    allowed = kind + (" " + ", ".join(bounds) if bounds else "")
    return {"key": key, "description": field.description, "seed": extra.get("seed"),
            "unit": extra.get("unit", ""), "default": field.default, "allowed": allowed}

#: Longest value quoted back in an error line.
MAX_QUOTED = 60

#: What a key of each type expects, and what a TOML value of each type is called.
_EXPECTED = {bool: "true or false", int: "an integer", float: "a number", str: "text in quotes"}
_TYPE_ERRORS = {"bool_type", "int_type", "float_type", "string_type"}
_RANGE_ERRORS = {"greater_than": "greater than", "greater_than_equal": "greater than or equal to",
                 "less_than": "less than", "less_than_equal": "less than or equal to"}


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
        if isinstance(value, bool):
            text = str(value).lower()
        elif isinstance(value, (datetime.date, datetime.time)):
            text = value.isoformat()
        else:
            text = repr(value)
    except RecursionError:
        text = "[[…]]"
    return text if len(text) <= MAX_QUOTED else text[:MAX_QUOTED - 1] + "…"


def _validation_message(err: ValidationError, data: dict, where: str, overridden=()) -> str:
    first = err.errors()[0]
    loc = [str(p) for p in first["loc"]]
    if len(loc) == 3 and loc[2] in ("float", "str"):  # a member of a number-or-"auto" key
        loc = loc[:2]
        if first["type"] in _TYPE_ERRORS | {"finite_number"}:
            got = first.get("input")
            what = ("a finite number" if isinstance(got, float) and not math.isfinite(got)
                    else f'"auto" or a number, not {_toml_kind(got)}')
            first = dict(first, type="value_error", msg=f"expected {what}")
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
    elif first["type"] in _RANGE_ERRORS:
        bound = next(iter(first.get("ctx", {}).values()), None)  # pydantic spells 1e300 out
        if isinstance(bound, (int, float)):
            shown = str(bound) if isinstance(bound, int) else f"{bound:g}"
            reason = f"Input should be {_RANGE_ERRORS[first['type']]} {shown}"
    elif first["type"] == "value_error":
        reason = first["msg"].removeprefix("Value error, ")
    elif first["type"] == "finite_number":
        reason = "expected a finite number"
    elif first["type"] == "string_too_short":
        reason = "must not be empty"
    return f"{where}: {key} = {_quoted(value)}{source}: {reason}{allowed}"


def _round_down(x: float, digits: int = 3) -> str:
    """x rounded down to ``digits`` significant digits, so the value named passes the check."""
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return f"{math.floor(x / scale) * scale:.{digits}g}"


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
