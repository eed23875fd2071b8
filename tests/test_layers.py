"""The layers: nothing below the engine runs a kernel. The effects (granmd/effects/) import
neither the engine, the simulation nor the restitution calibration (which runs the kernel);
the engine (granmd/engine/) imports neither the simulation nor the calibration — a number an
effect needs that takes a kernel run to find is resolved above them (granmd/derived.py), and a
scene that still needs it is refused by the engine."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from granmd.config import load_scene
from granmd.errors import GranmdError

ROOT = Path(__file__).resolve().parents[1] / "granmd"
ABOVE = ("granmd.simulation", "granmd.restitution", "granmd.run", "granmd.studies",
         "granmd.analysis", "granmd.cli")


def imported(path: Path) -> set[str]:
    """Every module ``path`` imports, at its top or inside its functions."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


@pytest.mark.parametrize("layer, forbidden", [
    ("effects", ABOVE + ("granmd.engine", "granmd.derived")),
    ("engine", ABOVE),
])
def test_nothing_below_the_engine_imports_what_runs_a_kernel(layer, forbidden):
    for path in sorted((ROOT / layer).glob("*.py")):
        bad = sorted(m for m in imported(path) if m.startswith(forbidden))
        assert not bad, f"{path.relative_to(ROOT.parent)} imports {bad}"


def test_the_engine_refuses_a_scene_whose_numbers_are_not_resolved():
    from granmd import engine
    from granmd.derived import resolve
    from granmd.scene import engine_numbers

    sc = load_scene(None, ["dynamics.restitution=0.9"])
    kernel_scene = resolve(sc)
    assert kernel_scene.dynamics.restitution == 0.0 and kernel_scene.dynamics.damping > 0.0
    from granmd.effects import enabled_effects
    from granmd.engine.structure import slot_tables

    effects = tuple(enabled_effects(sc))
    with pytest.raises(GranmdError, match="not resolved"):
        engine.pack_params(effects, slot_tables(effects), sc, engine_numbers(sc))
    hooke = load_scene(None, ['contact.model="hooke"', "dynamics.restitution=0.9"])
    assert resolve(hooke).contact.kn > 0.0 and resolve(hooke).dynamics.restitution == 0.9
