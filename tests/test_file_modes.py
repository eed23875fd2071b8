"""What granmd writes follows the umask: 0666 less it, as a plainly created file (a result
written beside its target and renamed into place included: mkstemp alone makes 0600, GSD 0640)."""

from __future__ import annotations

import os
import stat

import pytest

from conftest import run_scene, scene
from granmd.io.export import export_file


@pytest.fixture
def umask():
    def set_to(mask):
        os.umask(mask)

    old = os.umask(0o022)
    os.umask(old)
    yield set_to
    os.umask(old)


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.mark.parametrize("mask", [0o002, 0o077])
@pytest.mark.slow
def test_run_export_and_fields_files_follow_the_umask(mask, umask, small_runs, tmp_path):
    from granmd.analysis.fields import CoarseGrainedFields
    from granmd.io.reader import RunFile

    umask(mask)
    want = 0o666 & ~mask
    run = tmp_path / "run.h5"
    assert run_scene(scene("run.steps=20", path=run)).status == "complete"
    export_file(small_runs["periodic"], tmp_path / "a.gsd")
    export_file(small_runs["periodic"], tmp_path / "a.h5md", mdanalysis=True)
    with RunFile(small_runs["periodic"]) as f:
        fields = CoarseGrainedFields().compute(f)
    fields.write(tmp_path / "a_fields.h5")
    for name in ("run.h5", "a.gsd", "a.h5md", "a_fields.h5"):
        assert _mode(tmp_path / name) == want, (name, oct(_mode(tmp_path / name)), oct(want))
