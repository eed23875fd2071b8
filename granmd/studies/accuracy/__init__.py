"""What accuracy costs in time: a scene run at several time steps and neighbour-list settings,
each timed and compared with a reference run from the same initial state.

Settings (``granmd accuracy SCENE.toml``):

* dt = 2, 1, ½, ¼, ⅛ × the scene's dt at the scene's neighbour settings, and the reference at
  dt/16 (:data:`DT_FACTORS`, :data:`REFERENCE_FACTOR`);
* at the scene's dt: ``radius_factor`` ∈ {1.3, 2, 3} × ``interval`` ∈ {1, 10, 100} with the
  displacement safety on, and the three intervals at the scene's radius with the safety off
  (``half_skin2`` = ∞: the list is rebuilt only every ``interval`` steps).

Cost: wall seconds per simulated time unit τ of the scene's own kernel, compile excluded (the
kernel is built by ``Simulation.start``; only ``advance`` is timed), nothing written, median of
``repeats`` runs over the whole horizon.

Errors, each against the reference unless stated:

(a) energy, in a twin run with γ = 0 (no reference needed): the conserved budget
    E_b(t) = E_kin + U + E_grav + W_diss + E_safeguard − E_kicks − E_refeed (the effects' budget terms)
    gives the drift |slope·T|/E and the RMS fluctuation about the fitted line, std/E, with
    E = max(|E_b(0)|, max_t E_kin(t)); the order fit uses RMS(E_b(t) − E_b(0))/E.
(b) position: RMS minimum-image distance to the reference positions at the horizon t_p. Two
    reference runs 10⁻³ r_c apart separate as δ(t) ∝ e^{λt}; the position horizon is one
    Lyapunov time t_p = 1/λ: before it the error is the sum of the integrator's local errors,
    after it their exponential amplification by chaos (:data:`LYAPUNOV_TIMES`). Cut at the
    horizon, and the whole horizon when the runs do not separate (λ ≤ 0: strong damping
    contracts phase space).
(c) the scene's observable: for a silo the flow rate (−slope of silo_count, ``SiloFlow``); for a
    kicked scene the σ of a Gaussian fitted to the v_x histogram of the second half of the run
    (``GaussianFit``); otherwise the cooling curve, RMS of (T(t) − T_ref(t))/T_ref(t). After a
    few Lyapunov times every run is another realisation of the same physics, so the observable
    has a noise floor: its difference between the reference and a reference started 10⁻³ r_c
    away. Errors below it are not resolved, so the tolerance on (c) is max(tol, floor). The
    deterministic error of the damping scheme is T(t)'s error for t ≤ t_p (its order is fitted).
(d) missed pairs, for every neighbour run: at random steps (no aliasing with the rebuild
    interval) the pairs within r_c of a fresh list that the list in use does not hold.

Kicks replace one grain's velocity every *step*, so a kicked scene at another dt would be another
physical scene (kick rate 1/dt). For the errors the kicks are therefore applied from Python at the
scene's rate 1/dt_scene, the same grains and velocities in every run (``kicks``); the cost runs
use the scene's own kernel with its per-step kicks.

Modules: ``plan`` (settings, the common time grid), ``runs`` (timed and error runs),
``kicks``, ``measures`` (the errors above, the fitted orders), ``recommend``, ``study``
(:class:`AccuracyStudy`, which runs them in order), ``report`` (JSON and table), ``plots``.
"""

from granmd.studies.accuracy.measures import fitted_order
from granmd.studies.accuracy.plan import DT_FACTORS, REFERENCE_FACTOR, Setting
from granmd.studies.accuracy.plots import pareto_front, write_plot
from granmd.studies.accuracy.study import AccuracyStudy

__all__ = ["AccuracyStudy", "DT_FACTORS", "REFERENCE_FACTOR", "Setting", "fitted_order",
           "pareto_front", "write_plot"]
