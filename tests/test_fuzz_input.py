"""Fuzz: malformed scenes, files, options and targets through the real command line.

Every refused case must end with exit 2 (bad input) or 4 (a result could not be written),
exactly one line on stderr (``granmd: error: …``), no traceback, and no file left behind: no
output, no ``OUT.new``, no ``OUT.lock``, no partial export. A case whose input is valid (an
empty scene is the defaults) must run instead.

Most cases run in this process through click's ``CliRunner`` (the same ``main`` and the same
error handling a user meets, in milliseconds a case); a handful run as subprocesses, where the
interpreter's own recursion limit and stderr are exactly a user's.

Read-only targets: a read-only tmpfs is mounted where the test may mount (root with
CAP_SYS_ADMIN; chmod does not stop root); elsewhere a non-root user gets a directory of mode
0555. Root without mount rights cannot make a read-only directory: those cases are skipped then.
A full disk is a tmpfs of one page, where mounting is allowed (skipped elsewhere).
"""

from __future__ import annotations

import json
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Literal, get_args, get_origin

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from granmd import config
from granmd.cli import main

#: The scene every generated case starts from: few steps, so a case accepted by mistake costs
#: little (and still fails: it leaves an output file).
BASE = {"run": {"steps": "5"}, "output": {"path": '"out.h5"'}}

BOOL_BAD = ["1", "0", '"yes"', '"true"', "1.0", "[true]", "{}"]
INT_BAD = ["true", '"64"', "64.0", "1.5", "nan", "inf", "[1]", "{}", "1979-05-27",
           "99999999999999999999", "-99999999999999999999", "9223372036854775808"]
FLOAT_BAD = ["true", "false", '"1.0"', "[1.0]", "{}", "nan", "-nan", "inf", "-inf", "1e400",
             "-1e400", "1e308", "-1e-300", "1979-05-27T07:32:00Z", "1" * 400]
STR_BAD = ["1", "true", "1.5", '["a"]', "{}", "1979-05-27"]


def _toml(sections: dict) -> str:
    return "".join(f"[{sec}]\n" + "".join(f"{k} = {v}\n" for k, v in body.items()) + "\n"
                   for sec, body in sections.items())


def _with(sec: str, name: str, literal: str) -> str:
    data = {s: dict(b) for s, b in BASE.items()}
    data.setdefault(sec, {})[name] = literal
    return _toml(data)


def _bounds(key: str) -> list[str]:
    """Integers just outside the key's documented range."""
    sec, name = key.split(".")
    out = []
    for meta in config.SECTIONS[sec].model_fields[name].metadata:
        if getattr(meta, "ge", None) is not None:
            out.append(str(meta.ge - 1))
        if getattr(meta, "le", None) is not None:
            out.append(str(meta.le + 1))
    return out


def scene_cases() -> list[tuple[str, bytes]]:
    """(id, scene file bytes) of every malformed scene; each must be refused."""
    cases = []
    for key in config.all_keys():
        sec, name = key.split(".")
        ann = config.SECTIONS[sec].model_fields[name].annotation
        choices = get_args(ann) if get_origin(ann) is Literal else ()
        if ann == float | str:  # "auto" or a number in range
            values = dict.fromkeys(FLOAT_BAD + ["-1", '"AUTO"', '"auto "', '""', "[1.0]"]
                                   + (["0"] if name == "kt" else []))
        elif ann == list[float]:  # a list of numbers (initial.region's rectangle)
            values = dict.fromkeys(['"1"', "1.0", "true", "[1.0]", "[1.0, 2.0, 3.0]",
                                    '[1.0, 2.0, 3.0, "4"]', "[nan, 0.0, 1.0, 1.0]",
                                    "[3.0, 0.0, 1.0, 1.0]", "[0.0, 0.0, 1e9, 1.0]",
                                    "[[0.0], 0.0, 1.0, 1.0]", '"x"', '["a", "b", "c", "d"]',
                                    "[1.0, 1.0, 0.0, 2.0]"])
        elif choices:  # one of named values: anything else, and a near miss of each
            values = dict.fromkeys(STR_BAD + ['""', '"other"']
                                   + [f'"{c.upper()}"' for c in choices] + [f'"{c} "' for c in choices])
        else:
            values = dict.fromkeys({bool: BOOL_BAD, int: INT_BAD + _bounds(key),
                                    float: FLOAT_BAD, str: STR_BAD}[ann])
        cases += [(f"{key}={v[:20]}", _with(sec, name, v).encode()) for v in values]
    cases += [
        ("system.lx=1e-300", _with("system", "lx", "1e-300").encode()),
        ("system.ly=5e-324", _with("system", "ly", "5e-324").encode()),
        ("system.lx=0.5", _with("system", "lx", "0.5").encode()),
        ("output.path=empty", _with("output", "path", '""').encode()),
        ("output.path=dir", _with("output", "path", '"."').encode()),
        ("output.path=missing-dir", _with("output", "path", '"no/such/dir/o.h5"').encode()),
        ("output.path=300 chars", _with("output", "path", '"' + "o" * 300 + '"').encode()),
        ("output.path=1 MB", _with("output", "path", '"' + "o" * 1_000_000 + '"').encode()),
        ("output.path=NUL", _with("output", "path", '"a\\u0000b"').encode()),
        ("initial.file=NUL", _with("initial", "file", '"a\\u0000b"').encode()),
        ("initial.file=missing", _with("initial", "file", '"no-such.h5"').encode()),
        ("initial.file=dir", _with("initial", "file", '"."').encode()),
        ("initial.file=scene", _with("initial", "file", '"scene.toml"').encode()),
        ("initial.file=device", _with("initial", "file", f'"{os.devnull}"').encode()),
        ("n=400 in 20x20", _with("system", "n_particles", "400").encode()),
        ("grains.size_ratio=0", _with("grains", "size_ratio", "0.0").encode()),
        ("grains.size_ratio=11", _with("grains", "size_ratio", "11.0").encode()),
        ("grains.small_fraction=1.5", _with("grains", "small_fraction", "1.5").encode()),
        ("grains.small_fraction=-0.5", _with("grains", "small_fraction", "-0.5").encode()),
        ("grains.min>max", _toml({**BASE, "grains": {"dispersity": '"uniform"', "min": "1.5",
                                                      "max": "1.2"}}).encode()),
        ("bidisperse 1:3 in 20x20", _toml({**BASE, "grains": {
            "dispersity": '"bidisperse"', "size_ratio": "3.0"}}).encode()),
    ]
    structural = {
        "unknown key": "[system]\nn_particle = 64\n",
        "unknown section": "[sytem]\nlx = 3\n",
        "top-level key": "steps = 5\n",
        "section as value": "system = 3\n",
        "array of tables": "[[system]]\nlx = 20\n",
        "nested table": "[system.sub]\nx = 1\n",
        "dotted value": "[system]\nlx.x = 1\n",
        "duplicate key": "[system]\nlx = 20\nlx = 30\n",
        "duplicate section": "[system]\nlx = 20\n[system]\nly = 20\n",
        "key and table": "[system]\nlx = 20\n[system.lx]\n",
        "unclosed header": "[system\n",
        "no value": "[system]\nlx =\n",
        "no key": "[system]\n= 3\n",
        "two values": "[system]\nlx = 1 2\n",
        "unterminated string": "[system]\nlx = 'abc\n",
        "bad escape": '[output]\npath = "\\q"\n',
        "bare word": "[output]\npath = out.h5\n",
        "NUL byte": "[run]\nsteps = 5\x00\n",
        "control char": "[run]\nsteps = 5\x01\n",
        "leading zero": "[run]\nsteps = 05\n",
        "heading only junk": "]]]\n",
        "unicode junk": "[système]\nλ = 1\n",
        "deep array 50": "[system]\nlx = " + "[" * 50 + "]" * 50 + "\n",
        "deep array 5000": "[system]\nlx = " + "[" * 5000 + "]" * 5000 + "\n",
        "deep array 100000 unclosed": "[system]\nlx = " + "[" * 100_000 + "\n",
        "deep inline table 5000": "a = " + "{b = " * 5000 + "1" + "}" * 5000 + "\n",
        "deep header 5000": "[" + ".".join(["a"] * 5000) + "]\n",
        "many duplicate keys": "[system]\n" + "lx = 20\n" * 10_000,
    }
    cases += [(name, text.encode()) for name, text in structural.items()]
    rnd = random.Random(20)
    binary = {
        "random bytes 1": bytes(rnd.randrange(256) for _ in range(512)),
        "random bytes 2": bytes(rnd.randrange(256) for _ in range(65536)),
        "PNG header": b"\x89PNG\r\n\x1a\n" + bytes(64),
        "gzip header": b"\x1f\x8b\x08\x00" + bytes(64),
        "ELF header": b"\x7fELF\x02\x01\x01" + bytes(64),
        "HDF5 signature": b"\x89HDF\r\n\x1a\n" + bytes(64),
        "UTF-16 scene": "[run]\nsteps = 5\n".encode("utf-16"),
        "latin-1 text": "[output]\npath = 'é.h5'\n".encode("latin-1"),
        "only NULs": bytes(1024),
    }
    cases += list(binary.items())
    return cases


SCENE_CASES = scene_cases()


def test_the_generator_has_at_least_150_cases():
    assert len(SCENE_CASES) >= 150
    assert len({name for name, _ in SCENE_CASES}) == len(SCENE_CASES)  # ids are unique


@pytest.fixture(scope="module")
def runner():
    return CliRunner()


def _refused(result, allowed=(2,)) -> str:
    """The one stderr line of a refusal; asserts exit code, one line, no traceback."""
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        f"crashed: {result.exception!r}"
    assert result.exit_code in allowed, (result.exit_code, result.stderr[-500:])
    err = result.stderr
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, lines[:5]
    assert lines[0].startswith("granmd: error: "), lines[0][:200]
    return lines[0]


def _files(d: Path) -> set[str]:
    return {p.name for p in d.iterdir()}


@pytest.mark.parametrize("name,content", SCENE_CASES, ids=[c[0] for c in SCENE_CASES])
def test_malformed_scene_is_refused_in_one_line(name, content, runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.toml").write_bytes(content)
    before = _files(tmp_path)
    line = _refused(runner.invoke(main, ["run", "scene.toml", "-q"]))
    assert _files(tmp_path) == before, "a file was left behind"
    assert len(line) <= 2100


SET_CASES = {
    "bool as yes": ["kicks.enabled=yes"],
    "int as text": ['system.n_particles="64"'],
    "int as float": ["system.n_particles=64.0"],
    "bool for number": ["system.initial_ke=true"],
    "nan dt": ["dynamics.dt=nan"],
    "inf dt": ["dynamics.dt=inf"],
    "huge stride": ["output.flush_every=99999999999999999999"],
    "no equals": ["dynamics.dt"],
    "no section": ["steps=5"],
    "three parts": ["a.b.c=1"],
    "unknown section": ["nosuch.key=1"],
    "unknown key": ["system.nosuch=1"],
    "section as value": ["system=3"],
    "empty path": ["output.path=''"],
    "deep value": ["run.steps=" + "[" * 5000 + "]" * 5000],
    "empty value for number": ["system.lx="],
}


@pytest.mark.parametrize("sets", SET_CASES.values(), ids=SET_CASES.keys())
def test_malformed_set_is_refused_in_one_line(sets, runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.toml").write_text(_toml(BASE))
    args = ["run", "scene.toml", "-q"]
    for item in sets:
        args += ["--set", item]
    before = _files(tmp_path)
    _refused(runner.invoke(main, args))
    assert _files(tmp_path) == before


def _special_paths(d: Path) -> dict[str, str]:
    good = d / "good.toml"
    good.write_text(_toml(BASE))
    (d / "adir").mkdir()
    os.symlink(d / "adir", d / "link-to-dir")
    os.symlink(d / "nothing", d / "dangling")
    os.symlink(d / "loop", d / "loop")
    os.mkfifo(d / "fifo")
    return {"directory": "adir", "symlink to a directory": "link-to-dir",
            "dangling symlink": "dangling", "symlink loop": "loop", "fifo": "fifo",
            "missing": "missing.toml", "under a file": "good.toml/x.toml",
            "character device": os.devnull}


@pytest.mark.parametrize("which", ["directory", "symlink to a directory", "dangling symlink",
                                   "symlink loop", "fifo", "missing", "under a file",
                                   "character device"])
def test_scene_path_that_is_no_scene_file_is_refused(which, runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _special_paths(tmp_path)[which]
    before = _files(tmp_path)
    _refused(runner.invoke(main, ["run", path, "-q"]))
    assert _files(tmp_path) == before


OPTION_CASES = {
    "output is a directory": ["-o", "adir"],
    "output in a missing directory": ["-o", "no/such/o.h5"],
    "output under a file": ["-o", "good.toml/o.h5"],
    "force and resume": ["--force", "--resume", "-o", "o.h5"],
    "bad max-wall": ["--max-wall", "soon", "-o", "o.h5"],
    "bad status-every": ["--status-every", "often", "-o", "o.h5"],
    "unknown option": ["--bogus", "-o", "o.h5"],
    "log is a directory": ["--log", "adir", "-o", "o.h5"],
}


@pytest.mark.parametrize("extra", OPTION_CASES.values(), ids=OPTION_CASES.keys())
def test_bad_run_option_is_refused_in_one_line(extra, runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "good.toml").write_text(_toml(BASE))
    (tmp_path / "adir").mkdir()
    before = _files(tmp_path)
    _refused(runner.invoke(main, ["run", "good.toml", "-q", *extra]))
    assert _files(tmp_path) == before


def test_existing_output_is_refused_and_untouched(runner, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "good.toml").write_text(_toml(BASE))
    (tmp_path / "o.h5").write_bytes(b"precious")
    _refused(runner.invoke(main, ["run", "good.toml", "-q", "-o", "o.h5"]))
    assert (tmp_path / "o.h5").read_bytes() == b"precious"
    assert _files(tmp_path) == {"good.toml", "o.h5"}


ACCEPTED = {
    "empty file": b"",
    "comments only": b"# nothing here\n\n# at all\n",
    "CRLF line ends": b"[run]\r\nsteps = 5\r\n",
    "byte-order mark": "\ufeff[run]\nsteps = 5\n".encode(),
    "integer for a number": b"[system]\nlx = 20\nly = 20\n",
    "huge empty box": b"[system]\nlx = 1000000\nly = 1000000\n",
    "smallest normal dt": b"[dynamics]\ndt = 2.2250738585072014e-308\n",
    "denormal initial_ke": b"[system]\ninitial_ke = 5e-324\n",
}


@pytest.mark.parametrize("content", ACCEPTED.values(), ids=ACCEPTED.keys())
def test_valid_edge_scene_runs(content, runner, tmp_path, monkeypatch):
    """Valid input is no error: these run (5 steps) and write their file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.toml").write_bytes(content)
    result = runner.invoke(main, ["run", "scene.toml", "-q", "-o", "o.h5", "--set", "run.steps=5"])
    assert result.exit_code == 0, (result.stderr, result.exception)
    assert result.stderr == ""
    assert _files(tmp_path) == {"scene.toml", "o.h5"}


# --- as a user meets it: separate processes ----------------------------------------------------
def _cli(*args, cwd, timeout=120):
    return subprocess.run([sys.executable, "-m", "granmd", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout)


SUBPROCESS_CASES = {
    "deep array 5000": ("[system]\nlx = " + "[" * 5000 + "]" * 5000 + "\n").encode(),
    "binary": bytes(random.Random(7).randrange(256) for _ in range(4096)),
    "bool for a number": b"[system]\ninitial_ke = true\n",
    "huge stride": b"[output]\nsteps_per_display = 99999999999999999999\n",
    "empty output path": b'[output]\npath = ""\n',
    "box below a grain": b"[system]\nlx = 1e-300\n",
}


@pytest.mark.parametrize("content", SUBPROCESS_CASES.values(), ids=SUBPROCESS_CASES.keys())
def test_refusal_in_a_fresh_process(content, tmp_path):
    (tmp_path / "scene.toml").write_bytes(content)
    r = _cli("run", "scene.toml", "-q", cwd=tmp_path)
    assert r.returncode == 2, r.stderr[-2000:]
    assert "Traceback" not in r.stderr and len(r.stderr.splitlines()) == 1, r.stderr[-2000:]
    assert r.stderr.startswith("granmd: error: ")
    assert _files(tmp_path) == {"scene.toml"}


def test_a_directory_as_scene_is_one_line_in_a_fresh_process(tmp_path):
    r = _cli("run", str(tmp_path), cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1 and "directory" in r.stderr


def test_tiny_dt_starts_at_once(tmp_path):
    """dt = 1e-300 runs (time still advances: 200 steps reach t = 2e-298); the restitution
    report before the first step no longer integrates 1e302 steps. 60 s is the hang's old
    floor, far above the few seconds the run takes."""
    (tmp_path / "scene.toml").write_text("")
    r = _cli("run", "scene.toml", "-o", "o.h5", "--set", "dynamics.dt=1e-300", "--set",
             "run.steps=200", cwd=tmp_path, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "restitution:" in r.stdout and "steps=200" in r.stdout


# --- analyze, export, render -------------------------------------------------------------------
@pytest.fixture(scope="module")
def good_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    (d / "scene.toml").write_text("")
    r = CliRunner().invoke(main, ["run", str(d / "scene.toml"), "-q", "-o", str(d / "good.h5"),
                                  "--set", "run.steps=40", "--set",
                                  "output.steps_per_display=10"])
    assert r.exit_code == 0, r.stderr
    return d / "good.h5"


def _foreign_files(d: Path, good: Path) -> dict[str, Path]:
    """Inputs that are no usable granmd output file."""
    out = {}
    data = good.read_bytes()
    for cut in (0, 1, 8, 100, len(data) // 2, len(data) - 1):
        p = d / f"truncated-{cut}.h5"
        p.write_bytes(data[:cut])
        out[f"truncated at {cut} bytes" if cut < 200 else f"truncated to {cut / len(data):.0%}"] = p

    def h5(name, build):
        p = d / f"{name}.h5"
        with h5py.File(p, "w") as f:
            build(f)
        out[name] = p

    h5("plain data", lambda f: f.create_dataset("data", data=np.arange(10)))
    h5("another creator", lambda f: f.create_group("h5md/creator").attrs.update({"name": "lammps"}))
    h5("creator only", lambda f: f.create_group("h5md/creator").attrs.update({"name": "granmd"}))

    def bad_box(f):
        f.create_group("h5md/creator").attrs["name"] = "granmd"
        f["particles/all/box/edges"] = np.array([1.0])

    h5("box of one edge", bad_box)

    def text_box(f):
        f.create_group("h5md/creator").attrs["name"] = "granmd"
        f["particles/all/box/edges"] = np.array([b"a", b"b"])

    h5("box of text", text_box)

    def copy_and(name, edit):
        p = d / f"{name}.h5"
        shutil.copy(good, p)
        with h5py.File(p, "a") as f:
            edit(f)
        out[name] = p

    def flat_positions(f):
        del f["particles/all/position/value"]
        f["particles/all/position/value"] = np.zeros(7)

    copy_and("positions of rank 1", flat_positions)

    def no_frames_no_obs(f):
        del f["particles/all/position"]
        del f["particles/all/velocity"]
        del f["observables"]

    copy_and("no frames and no observables", no_frames_no_obs)
    (d / "text.h5").write_text("not HDF5 at all\n")
    out["text"] = d / "text.h5"
    (d / "adir").mkdir()
    out["directory"] = d / "adir"
    out["missing"] = d / "missing.h5"
    os.symlink(d / "nothing.h5", d / "dangling.h5")
    out["dangling symlink"] = d / "dangling.h5"
    return out


COMMANDS = {
    "analyze": lambda src, d: ["analyze", src],
    "analyze --json --csv": lambda src, d: ["analyze", src, "--json", "--csv", str(d / "csv")],
    "analyze --fields": lambda src, d: ["analyze", src, "--fields", str(d / "fields")],
    "export gsd": lambda src, d: ["export", src, str(d / "o.gsd")],
    "export mdanalysis": lambda src, d: ["export", src, str(d / "o.h5md"), "--mdanalysis"],
    "render gif": lambda src, d: ["render", src, str(d / "o.gif"), "--no-progress"],
    "render dashboard": lambda src, d: ["render", src, str(d / "o.png"), "--dashboard"],
}
FOREIGN = ["truncated at 0 bytes", "truncated at 1 bytes", "truncated at 8 bytes",
           "truncated at 100 bytes", "truncated to 50%", "truncated to 100%", "plain data",
           "another creator", "creator only", "box of one edge", "box of text",
           "positions of rank 1", "no frames and no observables", "text", "directory",
           "missing", "dangling symlink"]
#: Broken only in its frames, which export, render and analyze --fields need and the rest of
#: analyze does not read.
FRAMES_ONLY = {"positions of rank 1"}


@pytest.mark.parametrize("command", COMMANDS, ids=COMMANDS.keys())
def test_unusable_input_file_is_refused_in_one_line(command, good_file, tmp_path, runner):
    """Each unusable input with each command: exit 2, one line, no output (7 × 17 cases, less
    the analyses without --fields of a file broken only in its frames)."""
    inputs = tmp_path / "in"
    inputs.mkdir()
    files = _foreign_files(inputs, good_file)
    assert sorted(files) == sorted(FOREIGN)
    failures = []
    for name in FOREIGN:
        if command.startswith("analyze") and "--fields" not in command and name in FRAMES_ONLY:
            continue  # the analysis reads no frames: such a file is analysed
        out = tmp_path / "out"
        out.mkdir()
        result = runner.invoke(main, COMMANDS[command](str(files[name]), out))
        try:
            _refused(result)
            assert not list(out.iterdir()), f"left {sorted(_files(out))}"
        except AssertionError as err:
            failures.append(f"{name}: {err}")
        shutil.rmtree(out)
    assert not failures, failures


@pytest.fixture
def readonly_dir(tmp_path):
    """A directory nothing can be written into (see the module text); skips where none can be
    made."""
    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() != 0:
        d.chmod(0o555)
        yield d
        d.chmod(0o755)
        return
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(d)],
                             capture_output=True).returncode == 0
    if not mounted:
        pytest.skip("root without the right to mount: no read-only directory can be made")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], check=True)


#: Every command that writes results, with its target in the directory ``ro``.
READONLY_TARGETS = {
    "run into it": lambda src, ro: ["run", str(Path(__file__).parent.parent / "configs" /
                                               "default.toml"), "--set", "run.steps=10",
                                    "-o", str(ro / "x.h5")],
    "analyze --csv into it": lambda src, ro: ["analyze", src, "--csv", str(ro / "csv")],
    "analyze --csv it": lambda src, ro: ["analyze", src, "--csv", str(ro)],
    "analyze --plots into it": lambda src, ro: ["analyze", src, "--plots", str(ro / "p")],
    "analyze --fields into it": lambda src, ro: ["analyze", src, "--fields", str(ro / "f")],
    "analyze --fields it": lambda src, ro: ["analyze", src, "--fields", str(ro)],
    "export gsd": lambda src, ro: ["export", src, str(ro / "x.gsd")],
    "export mdanalysis": lambda src, ro: ["export", src, str(ro / "x.h5md"), "--mdanalysis"],
    "render gif": lambda src, ro: ["render", src, str(ro / "x.gif"), "--no-progress"],
    "render dashboard": lambda src, ro: ["render", src, str(ro / "x.png"), "--dashboard"],
}


@pytest.mark.parametrize("target", READONLY_TARGETS.values(), ids=READONLY_TARGETS.keys())
def test_read_only_target_is_exit_4_in_one_line(target, good_file, readonly_dir, runner):
    line = _refused(runner.invoke(main, target(str(good_file), readonly_dir)), allowed=(4,))
    assert "cannot write" in line and str(readonly_dir) in line
    assert not list(readonly_dir.iterdir())


@pytest.fixture
def full_dir(tmp_path):
    """A directory on a tmpfs of one 4 KiB page: the first result file fills it (root with
    CAP_SYS_ADMIN only; skipped elsewhere)."""
    d = tmp_path / "full"
    d.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4k", "tmpfs", str(d)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here: no full file system to write into")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], check=True)


#: The same result commands, into a full file system.
FULL_TARGETS = READONLY_TARGETS


@pytest.mark.parametrize("target", FULL_TARGETS.values(), ids=FULL_TARGETS.keys())
def test_full_disk_is_exit_4_and_leaves_no_partial_result(target, good_file, full_dir, runner):
    """No space: one line naming the target, exit 4, and the partial files removed; a file
    that was there before stays."""
    (full_dir / "keep.txt").write_text("kept")
    line = _refused(runner.invoke(main, target(str(good_file), full_dir)), allowed=(4,))
    assert "No space left on device" in line and str(full_dir) in line
    assert _files(full_dir) == {"keep.txt"} and (full_dir / "keep.txt").read_text() == "kept"


def test_read_only_target_in_a_fresh_process(good_file, readonly_dir):
    r = _cli("export", str(good_file), str(readonly_dir / "x.gsd"), cwd=readonly_dir.parent)
    assert r.returncode == 4 and len(r.stderr.splitlines()) == 1 and "Traceback" not in r.stderr
    assert not list(readonly_dir.iterdir())


def test_run_into_a_read_only_directory_is_refused(readonly_dir, runner, tmp_path, monkeypatch):
    """The lock file cannot be created: refused before anything else (exit 2), one line."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "good.toml").write_text(_toml(BASE))
    _refused(runner.invoke(main, ["run", "good.toml", "-q", "-o", str(readonly_dir / "o.h5")]),
             allowed=(2, 4))
    assert not list(readonly_dir.iterdir())


TARGET_CASES = {
    "export over itself": lambda g, d: ["export", g, g],
    "export exists": lambda g, d: ["export", g, str(d / "exists.gsd")],
    "export wrong suffix": lambda g, d: ["export", g, str(d / "o.txt")],
    "export md wrong suffix": lambda g, d: ["export", g, str(d / "o.gsd"), "--mdanalysis"],
    "export under a file": lambda g, d: ["export", g, str(d / "exists.gsd" / "o.gsd")],
    "export into missing dir": lambda g, d: ["export", g, str(d / "no" / "o.gsd")],
    "render exists": lambda g, d: ["render", g, str(d / "exists.gsd"), "--no-progress"],
    "render wrong suffix": lambda g, d: ["render", g, str(d / "o.txt"), "--no-progress"],
    "render dashboard not png": lambda g, d: ["render", g, str(d / "o.gif"), "--dashboard"],
    "render to before from": lambda g, d: ["render", g, str(d / "o.gif"), "--from", "2",
                                           "--to", "1"],
    "render every 0": lambda g, d: ["render", g, str(d / "o.gif"), "--every", "0"],
    "render under a file": lambda g, d: ["render", g, str(d / "exists.gsd" / "o.gif")],
    "analyze csv is a file": lambda g, d: ["analyze", g, "--csv", str(d / "exists.gsd")],
    "analyze csv under a file": lambda g, d: ["analyze", g, "--csv", str(d / "exists.gsd/c")],
    "analyze to before from": lambda g, d: ["analyze", g, "--from", "2", "--to", "1"],
    "analyze from not a number": lambda g, d: ["analyze", g, "--from", "soon"],
    "analyze fields is a file": lambda g, d: ["analyze", g, "--fields", str(d / "exists.gsd")],
    "analyze fields width 0": lambda g, d: ["analyze", g, "--fields", str(d / "f"),
                                            "--cg-width", "0"],
    "analyze fields width not a number": lambda g, d: ["analyze", g, "--fields", str(d / "f"),
                                                       "--cg-width", "wide"],
    "analyze fields grid too fine": lambda g, d: ["analyze", g, "--fields", str(d / "f"),
                                                  "--grid", "0.01"],
    "analyze grid without fields": lambda g, d: ["analyze", g, "--grid", "1"],
}


@pytest.mark.parametrize("args", TARGET_CASES.values(), ids=TARGET_CASES.keys())
def test_bad_target_or_option_is_refused(args, good_file, tmp_path, runner):
    """Bad targets and options: one line, exit 2 (4 where the system refused a write into a
    path under a file), the existing file untouched, nothing new."""
    (tmp_path / "exists.gsd").write_bytes(b"precious")
    before = _files(tmp_path)
    _refused(runner.invoke(main, args(str(good_file), tmp_path)), allowed=(2, 4))
    assert _files(tmp_path) == before
    assert (tmp_path / "exists.gsd").read_bytes() == b"precious"


def test_analysis_of_the_good_file_still_works(good_file, runner):
    """The fuzz's good file is good: the refusals above are about their inputs and targets."""
    result = runner.invoke(main, ["analyze", str(good_file), "--json"])
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["summary"]["steps"] == 40


# --- the error line itself ---------------------------------------------------------------------
def test_os_and_hdf5_errors_name_the_file_and_the_cause(tmp_path):
    """OS errors carry the file; HDF5's name it inside a message that may hold a newline."""
    import errno

    from granmd.cli import one_line, os_error
    from granmd.errors import InputFileError, OutputError

    err = os_error(OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "a.csv")))
    assert isinstance(err, OutputError) and err.exit_code == 4
    assert str(err) == f"cannot write {tmp_path / 'a.csv'}: No space left on device"
    hdf5 = OSError(errno.EROFS, "Unable to synchronously create file (unable to open file: "
                   "name = '/ro/x.h5', errno = 30, error message = 'Read-only file system', "
                   "flags = 13, o_flags = 242)")
    assert str(os_error(hdf5)) == "cannot write /ro/x.h5: Read-only file system"
    existing = tmp_path / "in.h5"
    existing.write_bytes(b"")
    read = OSError(f"Unable to synchronously open file (file read failed: time = Mon\n, "
                   f"filename = '{existing}', errno = 5, error message = 'Input/output error')")
    err = os_error(read)
    assert isinstance(err, InputFileError) and err.exit_code == 2
    assert str(err) == f"cannot read {existing}: Input/output error"
    assert one_line("a\nb  c\r\n") == "a b c"
    assert len(one_line("x" * 10_000)) == 2000


def test_an_allocation_beyond_memory_is_one_line(runner, tmp_path, monkeypatch):
    def no_memory(*args, **kwargs):
        raise MemoryError("Unable to allocate 3.5 TiB for an array")

    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.toml").write_text("")
    monkeypatch.setattr(config, "load_scene", no_memory)
    line = _refused(runner.invoke(main, ["run", "scene.toml", "-q"]))
    assert "not enough memory" in line and "3.5 TiB" in line
    assert _files(tmp_path) == {"scene.toml"}
