"""Golden trajectories: every dataset the seed configs and the guarded structures produce is
bit-identical to the reference commit named in tests/golden/digests.json.

Exact equality is the claim (same machine, same scene and seed → the same bytes), so there is
no tolerance. Datasets added since the reference are allowed; every reference dataset and
attribute must be present and equal — except an empty dataset of an event log the scene does
not keep (files no longer carry empty logs of effects that are off). To set a new reference on purpose (a change of physics,
written down in the docs): ``python tests/golden/make_golden.py``.
"""

import hashlib
import json
import os
import subprocess
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "golden"))
from scenes import SCENES, digest_file  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
with open(os.path.join(ROOT, "tests", "golden", "digests.json")) as fh:
    GOLDEN = json.load(fh)


#: The guarded structures beyond the four seed scenes: each compiles a kernel of its own, so they
#: run with the slow tests (GRANMD_SLOW=1, CI); the seed scenes run in the default selection.
SLOW = {"sorted_2048", "adaptive_silo_kicks", "safeguards", "shifted_force_1.5"}
CASES = [pytest.param(*s, id=s[0], marks=[pytest.mark.slow] if s[0] in SLOW else [])
         for s in SCENES]
assert SLOW <= {s[0] for s in SCENES}


#: Digests of empty datasets: a reference dataset may be absent only when it held nothing.
EMPTY = {hashlib.sha256(dt.encode() + b"(0,)").hexdigest() for dt in ("int64", "float64")}


@pytest.mark.parametrize("name,cfg,sets", CASES)
def test_scene_output_is_bit_identical_to_the_reference(name, cfg, sets, tmp_path):
    path = tmp_path / f"{name}.h5"
    cmd = [sys.executable, "-m", "granmd", "run", os.path.join(ROOT, cfg), "-o", path.name, "-q"]
    for s in sets:
        cmd += ["--set", s]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    got = digest_file(str(path))
    want = GOLDEN["scenes"][name]  # an empty dataset of a log the scene never writes may go
    missing = sorted(k for k in set(want) - set(got) if want[k] not in EMPTY)
    assert not missing, f"{name}: missing {missing}"
    differ = sorted(k for k in want if k in got and got[k] != want[k])
    assert not differ, (f"{name}: differs from {GOLDEN['commit']} in {differ[:8]}"
                        + "".join(f"\n  {k}: {want[k][:40]} -> {got[k][:40]}" for k in differ[:8]
                                  if "@" in k))
