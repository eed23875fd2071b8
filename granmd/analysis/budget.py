"""The energy budget of a run, from the budget terms stored beside ``total_energy``::

    E_conserved(t) = total_energy + Σ_term sign·term

equals its initial value to integration accuracy (an ASE-style thermostat budget). The terms and
their signs are the ones the file declares (each effect's observables with a ``budget_sign``,
:meth:`RunFile.budget_signs`). Reported: the final value of each term, the conserved sum at the start and end, its
drift, and the drift relative to the largest energy that moved (max ``|term|`` or
``|total_energy|``).
"""

from __future__ import annotations

import numpy as np

from granmd.io.reader import RunFile, Series


class EnergyBudget:
    """Energy budget of a :class:`RunFile` within an optional time window."""

    def __init__(self, t_from: float | None = None, t_to: float | None = None):
        self.t_from, self.t_to = t_from, t_to
        self.terms: dict[str, Series] = {}
        self.signs: dict[str, float] = {}
        self.time = self.total_energy = self.conserved = np.empty(0)

    def compute(self, run: RunFile) -> "EnergyBudget":
        """Read ``total_energy`` and the budget terms present in ``run``; returns self."""
        total = run.observable("total_energy").window(self.t_from, self.t_to)
        self.signs = run.budget_signs()
        self.terms = {name: run.observable(name).window(self.t_from, self.t_to)
                      for name in self.signs}
        n = min([len(total)] + [len(s) for s in self.terms.values()])
        self.time = total.time[:n]
        self.total_energy = np.asarray(total.value[:n], float)
        self.conserved = self.total_energy.copy()
        for name, series in self.terms.items():
            self.conserved += self.signs[name] * np.asarray(series.value[:n], float)
        return self

    @property
    def drift(self) -> float:
        return float(self.conserved[-1] - self.conserved[0]) if self.conserved.size else float("nan")

    @property
    def scale(self) -> float:
        """The largest energy that moved: max ``|term|`` or ``|total_energy|`` over the window."""
        values = [np.abs(self.total_energy)] + [np.abs(np.asarray(s.value, float))
                                                 for s in self.terms.values()]
        return float(max(v.max() for v in values)) if self.conserved.size else float("nan")

    def as_dict(self) -> dict:
        """The JSON ``summary.budget`` section."""
        if not self.conserved.size:
            return {}
        out = {name: float(series.value[len(self.time) - 1]) for name, series in self.terms.items()}
        out.update({"total_energy": float(self.total_energy[-1]),
                    "conserved_initial": float(self.conserved[0]),
                    "conserved_final": float(self.conserved[-1]),
                    "drift": self.drift,
                    "relative_drift": self.drift / self.scale if self.scale > 0 else 0.0})
        return out
