"""What the study reports: its results as a JSON-ready dict and as the printed table."""

from __future__ import annotations

import math

from granmd.studies.accuracy.measures import NOISE_PERTURBATION, observable_value
from granmd.studies.accuracy.plan import REFERENCE_FACTOR


def as_dict(study) -> dict:
    """Every number of ``study`` (an :class:`~granmd.studies.accuracy.study.AccuracyStudy`),
    non-finite ones as None."""
    from granmd.analysis.report import finite_or_none

    return finite_or_none({
        "horizon": study.horizon, "tol": study.tol, "repeats": study.repeats,
        "dt_scene": study.plan.dt0, "dt_reference": REFERENCE_FACTOR * study.plan.dt0,
        "observable": study.plan.kind,
        "observable_reference": observable_value(study.ref_observable),
        "observable_floor": study.observable_floor,
        "lyapunov": study.lyapunov, "position_horizon": study.position_horizon,
        "kicks_from_python": study.plan.kicks is not None,
        "order": study.order, "rows": study.rows, "recommendation": study.recommendation})


def value_text(v) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.4g}"


def table(study) -> str:
    """The table and the summary lines printed by the command."""
    head = (f"{'setting':<30} {'cost s/τ':>9} {'E drift':>8} {'E fluct':>8} "
            f"{'x err σ':>8} {study.plan.kind[:10]:>10} {'obs err':>8} {'missed':>8}  note")
    lines = [head, "-" * len(head)]

    def g(v):
        return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else (
            "inf" if math.isinf(v) else f"{v:.2e}")

    for r in study.rows:
        note = []
        if r["status"] != "ok":
            note.append(r["status"])
        if r["status_gamma0"] != "ok":
            note.append(f"γ=0 run: {r['status_gamma0']}")
        if r["not_allowed"] and r["safe"]:
            note.append("rejected by config")
        if r["group"] == "reference":
            note.append("reference")
        elif r["meets_tol"]:
            note.append("meets tol")
        missed = g(r["missed_fraction"]) if "missed_fraction" in r else ""
        lines.append(f"{r['setting']:<30} {g(r['cost']):>9} {g(r['energy_drift']):>8} "
                     f"{g(r['energy_fluctuation']):>8} {g(r['position_error']):>8} "
                     f"{value_text(r['observable']):>10} "
                     f"{g(r['observable_error']):>8} {missed:>8}  {', '.join(note)}")
    o = study.order
    lam = "not measurable" if not study.lyapunov > 0 else f"{study.lyapunov:.3g}/τ"
    lines += [
        "",
        f"horizon {study.horizon:g} τ; reference dt = {REFERENCE_FACTOR * study.plan.dt0:g}; cost = "
        f"median wall s per τ of {study.repeats} run(s), compile excluded",
        f"Lyapunov-like growth λ = {lam} (two references {NOISE_PERTURBATION:g} r_c apart): position error at "
        f"t_p = {study.position_horizon:.3g} τ " + ("(one Lyapunov time)" if study.lyapunov > 0
                                                    else "(the horizon: no separation)"),
        f"{study.plan.kind}: reference {value_text(observable_value(study.ref_observable))}"
        f", noise floor {g(study.observable_floor)} (a reference started {NOISE_PERTURBATION:g} r_c "
        f"away; errors below it are not resolved)",
        f"fitted order in dt: energy (γ = 0) {o['energy']:.2f}, position at t_p "
        f"{o['position']:.2f}, T(t ≤ t_p) {o['early_temperature']:.2f}, {study.plan.kind} "
        f"{o['observable']:.2f} (nan: errors within the noise floor)",
    ]
    if study.plan.kicks is not None:
        lines.append("kicks: errors from runs kicked at the scene's rate 1/dt (from Python), "
                     "cost from the scene's kernel (one kick per step)")
    for r in study.rows:
        if r["not_allowed"] and r["safe"]:
            lines.append(f"{r['setting']}: {r['not_allowed']}")
    if study.recommendation:
        rec = study.recommendation
        lines.append(f"recommended (tol {study.tol:g}): dynamics.dt = {rec['dt']:g}, "
                     f"neighbors.radius_factor = {rec['radius_factor']:g}, "
                     f"neighbors.interval = {rec['interval']} ({rec['cost']:.3g} s/τ)")
    else:
        lines.append(f"no setting meets tol {study.tol:g}; the reference dt is "
                     f"{REFERENCE_FACTOR * study.plan.dt0:g}")
    return "\n".join(lines)

