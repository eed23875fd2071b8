"""Scene validation and CLI manners: one clear line, exit 2, no traceback, no file."""

import os
import subprocess
import sys

import pytest

from granmd import config
from granmd.errors import ConfigError


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "granmd", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=600)


def test_defaults_are_the_seeds():
    s = config.load_scene(None)
    assert (s.system.n_particles, s.system.lx, s.system.ly, s.system.initial_ke) == (64, 20, 20, 10)
    assert (s.kicks.desired_ke, s.kicks.enabled, s.system.cutoff_factor) == (5.0, False, 1.0)
    assert (s.dynamics.damping, s.dynamics.dt, s.neighbors.interval) == (100.0, 0.001, 10)
    assert (s.silo.enabled, s.silo.aperture, s.output.steps_per_display) == (False, 5.0, 1)
    sg = s.safeguards
    assert not (sg.close_cutoff or sg.temperature_reduction or sg.slow_time_down)
    assert (s.run.steps, s.run.seed, s.output.path, s.neighbors.radius_factor) == (68000, 1, "out.h5", 1.3)


@pytest.mark.parametrize("body,needle", [
    ("[system]\nn_particle = 64\n", "unknown key 'system.n_particle' (did you mean 'system.n_particles'?)"),
    ("[sytem]\nlx = 3\n", "unknown section [sytem] (did you mean 'system'?)"),
    ("[system]\nlx = -1\n", "system.lx = -1: Input should be greater than 0; allowed: number > 0"),
    ("[system]\nn_particles = 'many'\n", "system.n_particles = 'many'"),
    ("[dynamics]\ndamping = 1000\n", "use dynamics.dt ≤ 0.000166"),  # rounded down: it passes
    ("[system]\nn_particles = 400\n", "the grains do not fit"),
    ("[silo]\nenabled = true\naperture = 30\n", "wider than system.lx"),
    ("[neighbors]\nradius_factor = 9\n", "exceeds half the smaller box side"),
    ("system = 3\n", "'system' must be a section"),
    ("[system\n", "not valid TOML"),
])
def test_config_errors_name_file_key_value_and_range(tmp_path, body, needle):
    p = tmp_path / "bad.toml"
    p.write_text(body)
    with pytest.raises(ConfigError) as err:
        config.load_scene(p)
    assert needle in str(err.value)
    assert str(p) in str(err.value)
    assert "\n" not in str(err.value)


def test_set_overrides_and_their_errors():
    s = config.load_scene(None, ["dynamics.dt=0.0005", "run.steps=1000", "output.path=x.h5"])
    assert s.dynamics.dt == 0.0005 and s.run.steps == 1000 and s.output.path == "x.h5"
    with pytest.raises(ConfigError, match="expected section.key=value"):
        config.load_scene(None, ["dynamics.dt"])
    with pytest.raises(ConfigError, match="did you mean 'dynamics.dt'"):
        config.load_scene(None, ["dynamics.dtt=1"])


def test_an_unknown_key_given_by_set_is_blamed_on_set(tmp_path):
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text("[silo]\nenabled = true\n")
    with pytest.raises(ConfigError) as err:
        config.load_scene(str(scene_file), ["silo.aperure=3"])
    assert str(err.value) == ("--set 'silo.aperure=3': unknown key 'silo.aperure' "
                              "(did you mean 'silo.aperture'?)")
    with pytest.raises(ConfigError, match=r"^--set 'sillo.aperture=3': unknown section \[sillo\]"):
        config.load_scene(str(scene_file), ["sillo.aperture=3"])
    scene_file.write_text("[silo]\naperure = 3\n")  # the file's own mistake stays the file's
    with pytest.raises(ConfigError, match=f"^{scene_file}: unknown key 'silo.aperure'"):
        config.load_scene(str(scene_file), [])


def test_granmd_config_round_trips():
    text = config.default_scene_toml()
    assert config.scene_from_toml_text(text, "config") == config.load_scene(None)
    assert text.count("\n# ") >= len(config.all_keys()) - 1  # a comment per key


def test_shipped_default_scene_and_docs_key_table_are_current():
    """configs/default.toml is `granmd config`'s output, docs/generated/keys.md is
    `granmd config --markdown`'s and the scene-keys page includes it: a changed default must reach
    all of them (`granmd config > configs/default.toml`,
    `granmd config --markdown > docs/generated/keys.md`)."""
    root = os.path.join(os.path.dirname(__file__), "..")
    with open(os.path.join(root, "configs", "default.toml"), encoding="utf-8") as fh:
        assert fh.read().strip() == config.default_scene_toml().strip()
    r = _cli("config", "--markdown")
    assert r.returncode == 0, r.stderr
    with open(os.path.join(root, "docs", "generated", "keys.md"), encoding="utf-8") as fh:
        assert fh.read() == r.stdout, "regenerate: granmd config --markdown > docs/generated/keys.md"
    with open(os.path.join(root, "docs", "keys.md"), encoding="utf-8") as fh:
        assert "```{include} generated/keys.md\n```" in fh.read()


def test_cli_config_error_is_one_line_exit_2_and_no_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[dynamics]\ndt = 'fast'\n")
    r = _cli("run", str(p), "-o", str(tmp_path / "o.h5"))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "dynamics.dt = 'fast'" in r.stderr
    assert "Traceback" not in r.stderr
    assert not os.path.exists(tmp_path / "o.h5")


def test_cli_refuses_to_overwrite_without_force(tmp_path):
    out = tmp_path / "o.h5"
    out.write_bytes(b"precious")
    empty = tmp_path / "empty.toml"
    empty.write_text("")  # the defaults
    r = _cli("run", "--set", "run.steps=10", "-o", str(out), str(empty))
    assert r.returncode == 2
    assert "exists; use --force" in r.stderr
    assert out.read_bytes() == b"precious"


def test_cli_missing_scene_and_bad_initial_file(tmp_path):
    r = _cli("run", str(tmp_path / "none.toml"))
    assert r.returncode == 2 and "no such scene file" in r.stderr
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    r = _cli("run", str(empty), "--set", f"initial.file='{junk}'", "-o", str(tmp_path / "o.h5"))
    assert r.returncode == 2 and "cannot open as HDF5" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o.h5").exists()


def test_version_and_help():
    r = _cli("--version")
    assert r.returncode == 0 and "granmd" in r.stdout
    for cmd in ("run", "config"):
        assert _cli(cmd, "--help").returncode == 0


def test_an_option_named_as_a_scene_key_points_to_set(tmp_path):
    from click.testing import CliRunner

    from granmd.cli import main

    scene_file = tmp_path / "s.toml"
    scene_file.write_text("")
    runner = CliRunner()
    r = runner.invoke(main, ["run", str(scene_file), "--steps", "100"], prog_name="granmd")
    assert r.exit_code == 2 and not (tmp_path / "out.h5").exists()
    assert r.output.strip() == ("granmd: error: no such option '--steps'; a scene key is set with "
                                "--set run.steps=… (see 'granmd run --help')")
    r = runner.invoke(main, ["run", str(scene_file), "--bogus"])
    assert r.exit_code == 2 and "--set" not in r.output.split(";")[-1].split("(see")[0]
