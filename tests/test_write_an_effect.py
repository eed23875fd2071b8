"""docs/write_an_effect.md builds its two worked effects: take a copy of granmd without them,
add each of the page's code blocks where its first line says, and run scenes with them.

The page's blocks are the recipe: a whole module (``# granmd/effects/<name>.py``), a section
class (``# granmd/config/sections.py: before class Scene``), the scene's field (``…: the last
field of class Scene``), an import and a registry entry (``# granmd/effects/__init__.py: …``).
The copy without an effect is made by taking exactly those blocks out of granmd (each must be
found once: the page is the code granmd ships); nothing else may name the effect, so a copy
without it imports and runs, and with the blocks put back from the page it runs the effect."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "write_an_effect.md"
EFFECTS = {"stokes_drag": "StokesDrag", "adhesion": "LinearAdhesion"}


def page_blocks() -> list[tuple[str, str]]:
    """(where, code) of each ```python block whose first line is a ``# granmd/…`` comment."""
    out = []
    for body in re.findall(r"```python\n(.*?)```", PAGE.read_text(), flags=re.S):
        first, _, code = body.partition("\n")
        if first.startswith("# granmd/"):
            out.append((first[2:].strip(), code))
    return out


def recipe(module: str) -> dict[str, str]:
    """The page's blocks of one effect: its file, section, field, import and registry entry."""
    blocks = page_blocks()
    start = next(k for k, (where, _) in enumerate(blocks)
                 if where == f"granmd/effects/{module}.py")
    names = ("file", "section", "field", "import", "entry")
    return dict(zip(names, (code for _, code in blocks[start:start + 5])))


def _cut(text: str, piece: str, what: str) -> str:
    assert text.count(piece) == 1, f"{what} is not in granmd exactly once as the page gives it"
    return text.replace(piece, "")


def without(tree: Path, module: str) -> None:
    """Take the page's blocks of ``module`` out of the granmd copy at ``tree``."""
    r = recipe(module)
    effect = tree / "granmd" / "effects" / f"{module}.py"
    assert effect.read_text() == r["file"], f"the page's {module}.py is not the shipped one"
    effect.unlink()
    sections = tree / "granmd" / "config" / "sections.py"
    text = _cut(sections.read_text(), r["section"] + "\n\n", f"{module}'s section")
    sections.write_text(_cut(text, r["field"], f"{module}'s field"))
    registry = tree / "granmd" / "effects" / "__init__.py"
    text = _cut(registry.read_text(), r["import"], f"{module}'s import")
    registry.write_text(_cut(text, r["entry"], f"{module}'s registry entry"))


def following_the_page(tree: Path, module: str) -> None:
    """Add ``module``'s blocks back as the page says where."""
    r = recipe(module)
    (tree / "granmd" / "effects" / f"{module}.py").write_text(r["file"])
    sections = tree / "granmd" / "config" / "sections.py"
    text = sections.read_text()
    text = text.replace("class Scene(BaseModel):", r["section"] + "\n\nclass Scene(BaseModel):")
    sections.write_text(_add_field(text, r["field"]))
    registry = tree / "granmd" / "effects" / "__init__.py"
    text = registry.read_text()
    base = "from granmd.effects.base import"
    text = text.replace(base, r["import"] + base, 1)
    registry.write_text(text.replace("\n]\n", "\n" + r["entry"] + "]\n", 1))


def _add_field(text: str, field: str) -> str:
    """``field`` as the last section of class Scene (after its last ``name: Model = Model()``)."""
    body = text.index("class Scene(BaseModel):")
    fields = list(re.finditer(r"\n    \w+: \w+ = \w+\(\)(?=\n)", text[body:]))
    end = body + fields[-1].end() + 1
    return text[:end] + field + text[end:]


@pytest.fixture(scope="module")
def trees(tmp_path_factory):
    """granmd without the two effects, and with them added back from the page."""
    out = {}
    for name in ("without", "from_page"):
        tree = tmp_path_factory.mktemp(name)
        shutil.copytree(ROOT / "granmd", tree / "granmd",
                        ignore=shutil.ignore_patterns("__pycache__"))
        for module in EFFECTS:
            without(tree, module)
        if name == "from_page":
            for module in EFFECTS:
                following_the_page(tree, module)
        out[name] = tree
    return out


def _granmd(tree, args, cwd):
    env = dict(os.environ, PYTHONPATH=str(tree))
    return subprocess.run([sys.executable, "-m", "granmd", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)


def test_nothing_else_in_granmd_names_the_effects():
    """Outside its own file and the two blocks of the registry module, no module of granmd
    names the effect's module or class (the engine reads only what the effect declares)."""
    for path in (ROOT / "granmd").rglob("*.py"):
        if path.name in {f"{m}.py" for m in EFFECTS} or path == ROOT / "granmd/effects/__init__.py":
            continue
        text = path.read_text()
        for module, cls in EFFECTS.items():
            assert cls not in text and f"effects.{module}" not in text, (path, cls)


DRAG_SCENE = """[system]
n_particles = 2
lx = 40.0
ly = 40.0
initial_ke = 1.0
[dynamics]
damping = 0.0
[drag]
coefficient = 2.0
[run]
steps = 2000
[output]
path = "drag.h5"
steps_per_display = 100
observables_every = 10
"""


def test_a_copy_without_them_refuses_their_sections(trees, tmp_path):
    (tmp_path / "scene.toml").write_text(DRAG_SCENE)
    done = _granmd(trees["without"], ["run", "scene.toml", "-q"], tmp_path)
    assert done.returncode == 2 and "unknown section [drag]" in done.stderr


@pytest.mark.slow
def test_the_drag_built_from_the_page_slows_grains_as_exp_minus_bt_over_m(trees, tmp_path):
    """Two free grains (no contact in 2 τ): |v| falls as exp(−b t/m), b = 2, m = 1, to
    rounding; total_energy + drag_work is constant to 1e-12 of the start (the drag is exact
    over a step and books exactly what it takes)."""
    (tmp_path / "scene.toml").write_text(DRAG_SCENE)
    done = _granmd(trees["from_page"], ["run", "scene.toml", "-q"], tmp_path)
    assert done.returncode == 0, done.stderr
    with h5py.File(tmp_path / "drag.h5") as f:
        v = f["/particles/all/velocity/value"][:]
        t = f["/particles/all/velocity/time"][:]
        e = f["/observables/total_energy/value"][:] + f["/observables/drag_work/value"][:]
        assert f["/observables/drag_work"].attrs["budget_sign"] == 1.0
    speed = np.hypot(v[..., 0], v[..., 1])
    np.testing.assert_allclose(speed, speed[0] * np.exp(-2.0 * t)[:, None], rtol=1e-11)
    assert np.abs(e - e[0]).max() < 1e-12 * e[0]


ADHESION_SCENE = """[system]
n_particles = 2
lx = 40.0
ly = 40.0
initial_ke = 0.0
[contact]
model = "hooke"
kn = 1000.0
[dynamics]
restitution = 0.5
dt = 0.0001
[adhesion]
max_force = 2.0
stiffness = 4.0
[initial]
file = "start.h5"
[run]
steps = 100000
[output]
path = "adhesion.h5"
steps_per_display = 100000
observables_every = 1000
"""


@pytest.mark.slow
def test_the_adhesion_built_from_the_page_captures_a_slow_pair(trees, tmp_path):
    """Two base grains 0.45σ apart — beyond the skin, within the pull's reach f/k = 0.5σ —
    at rest: the pull draws them together and, with e = 0.5, holds them: after 10 τ they are
    in contact (gap < 0) and the energy budget (total_energy + dissipated_work) closed to 1e-3
    of the well's depth f²/2k."""
    rc = 2 ** (1 / 6)
    x = np.array([[20.0, 20.0], [20.0 + rc + 0.45, 20.0]])
    with h5py.File(tmp_path / "start.h5", "w") as f:
        for what, value in (("position", x), ("velocity", np.zeros((2, 2)))):
            f[f"/particles/all/{what}/value"] = value[None]
            f[f"/particles/all/{what}/step"] = np.zeros(1, np.int64)
            f[f"/particles/all/{what}/time"] = np.zeros(1)
        f["/particles/all/box/edges"] = np.array([40.0, 40.0])
    (tmp_path / "scene.toml").write_text(ADHESION_SCENE)
    done = _granmd(trees["from_page"], ["run", "scene.toml", "-q"], tmp_path)
    assert done.returncode == 0, done.stderr
    with h5py.File(tmp_path / "adhesion.h5") as f:
        final = f["/particles/all/position/value"][-1]
        budget = (f["/observables/total_energy/value"][:]
                  + f["/observables/dissipated_work/value"][:])
    assert np.hypot(*(final[1] - final[0])) < rc
    assert np.abs(budget - budget[0]).max() < 1e-3 * 2.0**2 / (2 * 4.0)
