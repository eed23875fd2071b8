"""The hard cases: their long runs are marked ``slow`` and deselected by default
(``tests/selection.py``: ``GRANMD_SLOW=1``, ``--runslow`` or ``-m slow`` selects them);
``scripts/hard_cases.py`` runs every case, the slow ones included."""

import pytest


@pytest.fixture
def workdir(tmp_path):
    return str(tmp_path)
