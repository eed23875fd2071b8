"""Analysis of granmd output files, freud style: settings in the constructor, ``compute(...)``
returns self, results as attributes.

- :class:`RunFile` (``reader``): read-only access to an output file, partial or still written.
- :class:`GaussianFit` (``gaussian``): Origin-style Gaussian fit of a vx or vy histogram.
- :class:`MaxwellBoltzmann2D` (``maxwell``): speed histogram against the 2D Maxwell–Boltzmann law.
- :class:`Cooling` (``cooling``): 50 % and 10 % times and Haff's law T0/(1 + t/τ)².
- :class:`SiloFlow` (``flow``): flow rate, −slope of the silo count after the transient.
- :class:`BeverlooFit` (``beverloo``): W = C(D − k)^(3/2) and W = C(D − k)^β over apertures.
- :class:`EnergyBudget` (``budget``): the conserved sum of ``layout.BUDGET_SIGNS``.
- ``report.analyse_file``: all of the above for one file, as ``granmd analyze`` prints it.
"""

from granmd.analysis.beverloo import BeverlooFit
from granmd.analysis.budget import EnergyBudget
from granmd.analysis.cooling import Cooling
from granmd.analysis.flow import SiloFlow
from granmd.analysis.gaussian import GaussianFit
from granmd.analysis.maxwell import MaxwellBoltzmann2D
from granmd.analysis.reader import RunFile

__all__ = ["BeverlooFit", "Cooling", "EnergyBudget", "GaussianFit", "MaxwellBoltzmann2D",
           "RunFile", "SiloFlow"]
