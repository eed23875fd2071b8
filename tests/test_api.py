"""The public Python API: a scene from a dict or TOML with overrides, a run to a file with the
command line's runner, and a simulation stepped in memory with checkpoint and restore."""

import shutil
from pathlib import Path

import numpy as np
import pytest

import granmd
from granmd.errors import ConfigError, GranmdError
from granmd.io.reader import RunFile

ROOT = Path(__file__).resolve().parent.parent


def test_load_scene_from_dict_file_and_overrides(tmp_path):
    a = granmd.load_scene({"silo": {"enabled": True}}, {"silo.aperture": 4.0})
    assert a.silo.enabled and a.silo.aperture == 4.0
    b = granmd.load_scene("configs/kicks.toml", ["run.steps=10"])
    assert b.kicks.enabled and b.run.steps == 10
    with pytest.raises(ConfigError, match="silo.aperure"):
        granmd.load_scene(None, {"silo.aperure": 4.0})


def test_run_writes_the_file_the_command_line_writes(tmp_path):
    scene = granmd.load_scene(None, {"run.steps": 50})
    result = granmd.run_to_file(scene, tmp_path / "api.h5")
    assert result.status == "complete" and result.exit_code == 0
    with RunFile(tmp_path / "api.h5") as run:
        assert run.status == "complete" and len(run.observable("temperature").value) == 51


def test_step_in_memory_checkpoint_and_restore_bit_for_bit():
    scene = granmd.load_scene("configs/kicks.toml", {"output.steps_per_display": 100})
    sim = granmd.Simulation(scene)
    sim.start()
    assert sim.run_until(300) == granmd.Status.END and sim.step == 300
    sim.drain()
    saved = {k: np.array(v, copy=True) for k, v in sim.state().items()}
    sim.run_until(600)
    x_first = sim.positions().copy()
    sim.restore(saved)
    assert sim.step == 300
    sim.run_until(600)
    assert np.array_equal(sim.positions(), x_first)  # kicks and all: the same generator state
    assert sim.observable_columns[:3] == ("step", "time", "temperature")


def _docstring_example() -> str:
    """The example of granmd's docstring (the API page): the indented block after ``::``."""
    lines = granmd.__doc__.split("::\n", 1)[1].splitlines()
    block = []
    for line in lines[1:]:
        if line and not line.startswith("    "):
            break
        block.append(line[4:])
    return "\n".join(block)


def test_the_docstring_example_runs_and_runs_again(tmp_path, monkeypatch):
    """As a notebook cell run twice: the second run_to_file overwrites (force=True)."""
    shutil.copytree(ROOT / "configs", tmp_path / "configs")
    monkeypatch.chdir(tmp_path)
    code = _docstring_example()
    assert "granmd.Simulation(scene)" in code and "sim.restore(saved)" in code
    for _ in range(2):
        ns = {}
        exec(compile(code, "granmd.__doc__", "exec"), ns)  # noqa: S102 — the page's own code
        assert ns["result"].status == "complete" and ns["sim"].step == 1000
    with RunFile(tmp_path / "silo4.h5") as run:
        assert run.status == "complete"


def test_run_to_file_onto_an_existing_file_is_refused_without_force(tmp_path):
    scene = granmd.load_scene(None, {"run.steps": 20})
    out = tmp_path / "api.h5"
    assert granmd.run_to_file(scene, out).status == "complete"
    before = out.read_bytes()
    with pytest.raises(GranmdError, match="exists"):
        granmd.run_to_file(scene, out)
    assert out.read_bytes() == before
