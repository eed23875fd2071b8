"""Observation rows in one fixed set of columns, for tests that index them by number: the
accuracy study's columns (a scene without an effect reads its columns as zero)."""

from granmd.studies.accuracy.runs import COLUMNS, study_rows


def wide(sim, rows):
    """Observation rows of ``sim`` in the columns of :data:`COLUMNS`."""
    return study_rows(rows, sim.observable_columns)


__all__ = ["COLUMNS", "wide"]
