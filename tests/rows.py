"""Observation rows in one fixed set of columns, for tests that index them by number."""

import numpy as np

#: Observation columns the tests index by number (a scene without an effect reads its columns
#: as zero): the core columns, then every seed effect's observables.
COLUMNS = ("step", "time", "temperature", "kinetic_energy", "potential_energy", "total_energy",
           "gravitational_energy", "dissipated_work", "kick_energy", "safeguard_energy",
           "refeed_energy", "silo_count", "exited")


def wide(sim, rows):
    """Observation rows of ``sim`` in the columns of :data:`COLUMNS`."""
    out = np.zeros((len(rows), len(COLUMNS)))
    for k, name in enumerate(sim.observable_columns):
        out[:, COLUMNS.index(name)] = rows[:, k]
    return out
