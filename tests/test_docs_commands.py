"""Every command and code block of the manual runs as written.

The blocks of ``docs/*.md`` are read and sorted: commands (``granmd …``, ``python …``, ``mkdir``)
and Python code are run; everything else is text shown (a command's synopsis with its
placeholders, a message or a table granmd prints, a TOML excerpt) or a block that cannot run here
— each of those named in EXCLUDED with the reason. A fast test checks that sorting (no command
block escapes it, no exclusion is stale); the slow ones run the blocks, in the order of the
pages (the tutorial first, then every page's commands, then their Python code), in one
temporary directory that holds what a checkout holds (configs/, scripts/, docs/) and where the
README's Quick start has run. A run longer than STEPS_CAP steps gets ``--set
run.steps=STEPS_CAP`` added: the commands are checked, not the physics (the pages' measured
numbers come from scripts/, see docs/benchmarks.md). Each page gets a directory of its own: a
page's commands are written to be run from a checkout, not after another page's.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
#: The longest run a block runs (steps): 20 τ at the default dt, enough for --from 10.
STEPS_CAP = 20000
#: Words a command block's lines start with.
COMMANDS = ("granmd ", "python ", "pip install", "mkdir ", "for ", "sphinx-build", "dask ")
#: Blocks that are not run, by (page, start of their first line): why.
EXCLUDED = {
    ("tutorial.md", "pip install '.[test]' && pytest"): "the test suite itself",
    ("architecture.md", "pip install '.[docs]'"): "the manual's build: .ci/run runs it",
    ("index.md", "pip install '.[docs]'"): "the manual's build: .ci/run runs it",
    ("benchmarks.md", "python scripts/bench_vs_lammps.py"):
        "the measuring scripts take minutes to hours; test_docs_output checks what they write",
    ("clogging.md", "python scripts/clogging.py silo"): "a measuring script (minutes)",
    ("geometry_lammps.md", "python scripts/lammps_walls.py"):
        "a measuring script (10 min); tests/test_lammps_walls.py runs its cases",
    ("clogging.md", "granmd sweep configs/clogging-sweep.toml"):
        "a sweep of hours; tests/test_sweep.py runs a small grid the same way",
    ("seed_calibration.md", "python scripts/calibrate_seed.py"): "a calibration of hours",
    ("seed_calibration.md", "for s in 1 2 3 4 5 6; do"):
        "six runs of 10⁶ steps and more: the calibration scripts/calibrate_seed.py measures",
    ("sweep.md", "granmd sweep configs/beverloo-sweep.toml"):
        "a sweep of minutes on a cluster; tests/test_sweep.py runs a small grid the same way",
    ("sweep.md", "granmd sweep configs/beverloo-friction-sweep.toml"):
        "a sweep of hours; tests/test_sweep.py runs a small grid the same way",
    ("sweep.md", "dask scheduler --port 8786"): "needs a cluster's head and compute nodes",
    ("sweep.md", "from dask_jobqueue import SLURMCluster"): "needs a SLURM batch system",
    ("analysis.md", "from ovito.io import import_file"): "OVITO is not among granmd's extras",
    ("rheology.md", "granmd sweep configs/mu-of-i-sweep.toml"):
        "a sweep of ~30 min on 2 cores; tests/test_rheology.py fits a sweep's table the same way",
    ("rheology.md", "python scripts/rheology_table.py out-rheology"):
        "tabulates the sweep above, whose directory the docs' runner does not make",
    ("geometry_drum.md", "python scripts/drum_sweep.py run out-drum"):
        "four runs of minutes; tests/test_drum_analysis.py checks the analysis they feed",
    ("geometry_drum.md", "python scripts/bench.py --only walls"):
        "a benchmark of minutes; test_docs_output checks what it writes",
    ("geometry_drum.md", "python scripts/bench_ab.py --base /tmp/granmd-base-fc481cd"):
        "needs a checkout of the base commit at that path",
    ("geometry_hopper.md", "for a in 30 60 90; do"):
        "a sweep of ~30 min on 2 shared cores; tests/test_sweep.py runs a small grid the same way",
    ("geometry_obstacle.md", "python scripts/opening_start.py configs/obstacle-silo.toml --set"):
        "a sweep of ~40 min on 2 shared cores; tests/test_sweep.py runs a small grid the same way",
    ("write_an_effect.md", "# granmd/"):
        "pieces of granmd's files to write, not code to run: tests/test_write_an_effect.py "
        "builds granmd with them",
}
#: Pages whose blocks a test of their own runs (page → that test's file): not run here too.
#: tests/test_contact_docs.py runs every block of the contact page, its long commands shortened
#: (run lengths, the sweep's steps, the table's phases, the cooling seeds) and its refusal
#: checked for exit 2; run here as well, they would repeat it at full length (the hooke sweep
#: alone is ~8 min on a core).
RUN_ELSEWHERE = {"contact_models.md": "tests/test_contact_docs.py"}
#: Modules a Python block may need that only the [clients] extra brings (skipped without them,
#: a failure under GRANMD_CI=1).
CLIENTS = ("freud", "MDAnalysis")


@dataclass(frozen=True)
class Block:
    page: str
    index: int  # the block's place on its page, from 1
    info: str  # the fence's language ("" for none)
    text: str

    @property
    def first(self) -> str:
        return self.text.strip().splitlines()[0].strip() if self.text.strip() else ""

    @property
    def name(self) -> str:
        return f"{self.page}:{self.index}"


def blocks() -> list[Block]:
    found = []
    for path in sorted(DOCS.glob("*.md")):
        text = path.read_text(encoding="utf-8")
        fences = re.finditer(r"^```([^\n`]*)\n(.*?)^```\s*$", text, re.S | re.M)
        for k, m in enumerate(fences, 1):
            found.append(Block(path.name, k, m.group(1).strip(), m.group(2)))
    return found


def _excluded(block: Block, elsewhere: bool = True) -> str | None:
    if elsewhere and block.page in RUN_ELSEWHERE:
        return f"run by {RUN_ELSEWHERE[block.page]}"
    for (page, start), why in EXCLUDED.items():
        if block.page == page and block.first.startswith(start):
            return why
    return None


def kind(block: Block, elsewhere: bool = True) -> str:
    """``python``, ``commands``, ``excluded`` or ``text`` (shown, not run); ``elsewhere``
    False: what the block would be were its page not in RUN_ELSEWHERE."""
    if block.info.startswith("{"):  # {include}, {eval-rst}, {toctree}: Sphinx directives
        return "text"
    if _excluded(block, elsewhere) is not None:
        return "excluded"
    if block.info == "python":
        return "python"
    if block.info == "toml":
        return "text"
    lines = [ln.strip() for ln in block.text.splitlines() if ln.strip()]
    placeholder = re.compile(r"\[--|\b(FILE|SCENE|SWEEP|DIR|OUT)\b|\.\.\.|…")
    if lines and all(ln.startswith(COMMANDS) or ln.startswith(("-", "done")) for ln in lines) \
            and not any(placeholder.search(ln) for ln in lines):
        return "commands"
    return "text"


def commands(block: Block) -> list[str]:
    """The block's commands, continuation lines joined; a ``pip install … &&`` prefix dropped
    (the checkout under test is installed already)."""
    joined = block.text.replace("\\\n", " ")
    out = []
    for line in joined.splitlines():
        line = line.split("  #")[0].strip()
        if not line:
            continue
        line = re.sub(r"^pip install \S+ && ", "", line)
        out.append(line)
    return out


def _capped(command: str, where: Path = ROOT) -> str:
    """``command`` (run in ``where``) with ``--set run.steps=STEPS_CAP`` added to each
    ``granmd run`` in it that would run longer."""
    from granmd.config import load_scene

    parts = []
    for piece in command.split(" && "):
        words = shlex.split(piece)
        if words[:2] == ["granmd", "run"]:
            sets = [w.split("=", 1)[1] for w in words if w.startswith("run.steps=")]
            steps = int(sets[-1]) if sets else load_scene(where / words[2]).run.steps
            if steps > STEPS_CAP:
                piece += f" --set run.steps={STEPS_CAP}"
        parts.append(piece)
    return " && ".join(parts)


def _ordered() -> list[Block]:
    """The blocks to run: the tutorial's in order, then every other page's commands, then their
    Python code (the Python of the analysis page reads files its commands write)."""
    runnable = [b for b in blocks() if kind(b) in ("commands", "python")]
    tutorial = [b for b in runnable if b.page == "tutorial.md"]
    rest = [b for b in runnable if b.page != "tutorial.md"]
    return (tutorial + [b for b in rest if kind(b) == "commands"]
            + [b for b in rest if kind(b) == "python"])


def test_every_block_is_run_shown_or_excluded_with_a_reason():
    """The sorting the slow tests rely on: every command block runs unless excluded by name,
    every exclusion names a block that exists, and the pages have blocks of each kind."""
    found = blocks()
    kinds = {b.name: kind(b) for b in found}
    for (page, start), why in EXCLUDED.items():
        assert any(b.page == page and b.first.startswith(start) for b in found), \
            f"stale exclusion {page}: {start!r} ({why})"
    for b in found:  # a text block must not look like a runnable command
        if kinds[b.name] == "text" and b.info in ("", "sh"):
            assert not b.first.startswith(("granmd run configs/", "granmd analyze kicks")), b.name
    for page, runner in RUN_ELSEWHERE.items():  # the page exists and its runner reads it
        assert any(b.page == page and kinds[b.name] == "excluded" for b in found), page
        assert f'"{page}"' in (ROOT / runner).read_text(encoding="utf-8"), (page, runner)
    for b in found:  # what the runner reads: every python block and the sh blocks
        if b.page in RUN_ELSEWHERE and kind(b, elsewhere=False) == "commands":
            assert b.info == "sh", f"{b.name}: {RUN_ELSEWHERE[b.page]} runs sh blocks only"
    ordered = _ordered()
    assert ordered[0].page == "tutorial.md"
    assert not any(b.page in RUN_ELSEWHERE for b in ordered)
    assert sum(kinds[b.name] == "commands" for b in found) >= 12
    assert sum(kinds[b.name] == "python" for b in found) >= 5
    assert _capped("granmd run configs/kicks.toml --set run.steps=68000 -o k.h5").endswith(
        f"--set run.steps={STEPS_CAP}")
    assert _capped("granmd run configs/kicks.toml --set run.steps=500") == \
        "granmd run configs/kicks.toml --set run.steps=500"


@pytest.fixture(scope="module")
def checkouts(tmp_path_factory):
    """``checkout(page)``: the page's directory, holding what a checkout holds, where the
    README's Quick start has run (made at the page's first block)."""
    made = {}

    def checkout(page: str) -> Path:
        if page not in made:
            where = tmp_path_factory.mktemp(page.replace(".", "_"))
            for name in ("configs", "scripts", "docs"):
                shutil.copytree(ROOT / name, where / name, ignore=shutil.ignore_patterns("_build"))
            quick = _shell(_capped("granmd run configs/default.toml", where), where)
            assert quick.returncode == 0, quick.stderr
            assert (where / "out.h5").exists()
            made[page] = where
        return made[page]

    return checkout


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def _shell(command: str, where: Path) -> subprocess.CompletedProcess:
    granmd = f"{shlex.quote(sys.executable)} -m granmd"
    command = re.sub(r"(^|&& )granmd ", lambda m: f"{m.group(1)}{granmd} ", command)
    command = re.sub(r"(^|&& )python ", lambda m: f"{m.group(1)}{shlex.quote(sys.executable)} ",
                     command)
    return subprocess.run(["bash", "-c", command], cwd=where, env=_env(), capture_output=True,
                          text=True, timeout=1800)


@pytest.mark.slow
@pytest.mark.parametrize("block", _ordered(), ids=lambda b: b.name)
def test_the_block_runs_as_written(block, checkouts):
    checkout = checkouts(block.page)
    if block.info == "python":
        for module in CLIENTS:
            if re.search(rf"\bimport {module}\b|\b{module} as\b|import gsd.hoomd, {module}",
                         block.text):
                pytest.importorskip(module, reason=f"{module} not importable: "
                                                   f"pip install '.[clients]'")
        script = checkout / f"block_{block.page}_{block.index}.py"
        script.write_text(block.text, encoding="utf-8")
        done = subprocess.run([sys.executable, str(script)], cwd=checkout, env=_env(),
                              capture_output=True, text=True, timeout=1800)
        assert done.returncode == 0, f"{block.name}:\n{block.text}\n{done.stderr[-3000:]}"
        return
    for command in commands(block):
        done = _shell(_capped(command, checkout), checkout)
        assert done.returncode == 0, f"{block.name}: {command}\n{done.stderr[-3000:]}"
