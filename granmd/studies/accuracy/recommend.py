"""Which rows meet the tolerance, the recommended setting, and the orders in dt."""

from __future__ import annotations

import math

from granmd.studies.accuracy.measures import fitted_order
from granmd.studies.accuracy.plan import REFERENCE_FACTOR, Setting


def meets(row: dict, tol: float, floor: float) -> bool:
    """Every error within ``tol`` (the observable's within the noise ``floor`` when that is
    larger), accepted by the config, finished, timed."""
    return (not row["not_allowed"] and row["status"] == "ok" and row["status_gamma0"] == "ok"
            and row["energy_drift"] <= tol and row["energy_fluctuation"] <= tol
            and row["position_error"] <= tol
            and row["observable_error"] <= max(tol, floor)
            and row.get("missed_fraction", 0.0) <= tol and math.isfinite(row["cost"]))


def adds_no_error(row: dict, rows: list[dict], nb, tol: float) -> bool:
    """A neighbour setting at the scene's dt whose errors are within tol (or 10 %) of the
    scene's own neighbour setting ``nb`` at that dt, missing no pair: it can go with any dt."""
    own = next(r for r in rows if r["group"] == "dt" and r["dt_factor"] == 1.0)
    if row["status"] != "ok" or row["status_gamma0"] != "ok" or row["not_allowed"] \
            or row.get("missed_pairs", 0) or not math.isfinite(row["cost"]):
        return False
    if row["radius_factor"] == nb.radius_factor and row["interval"] == nb.interval:
        return True
    return all(row[k] <= max(tol, 1.1 * own[k])
               for k in ("energy_drift", "energy_fluctuation", "position_error",
                         "observable_error"))


def recommend(rows: list[dict], nb, tol: float, measure, progress) -> dict | None:
    """The largest passing dt with the cheapest neighbour setting that adds no error at the
    scene's dt, verified by a run (``measure(group, setting)``, its row inserted before the
    reference's) when that combination was not measured; the cheapest passing row when it is
    cheaper or the combination fails. None when no row passes."""
    passing = [r for r in rows if r["meets_tol"]]
    if not passing:
        return None
    dt_rows = [r for r in passing if r["group"] == "dt"]
    nb_rows = [r for r in rows if r["group"] in ("dt", "neighbours")
               and r["dt_factor"] == 1.0 and adds_no_error(r, rows, nb, tol)]
    best = min(passing, key=lambda r: r["cost"])
    if dt_rows and nb_rows:
        f = max(r["dt_factor"] for r in dt_rows)
        nb_row = min(nb_rows, key=lambda r: r["cost"])
        combo = Setting(f, nb_row["radius_factor"], nb_row["interval"])
        known = [r for r in rows if r["setting"] == combo.label()]
        if known:
            row = known[0]
        else:
            progress(f"checking the combination {combo.label()}")
            row = measure("combined", combo)
            rows.insert(len(rows) - 1, row)
        if row["meets_tol"] and row["cost"] <= best["cost"]:
            best = row
    return {k: best[k] for k in ("setting", "dt", "radius_factor", "interval", "cost")}


def orders(rows: list[dict], dt0: float, floor: float) -> dict:
    """Orders in dt: the energy error from every dt run (it needs no reference); errors
    against the reference from the runs with dt ≥ 4·dt_ref, where the reference's own error
    (coherent or not: collisions resolved at other phases) is at most a quarter of theirs at
    first order; the observable only where its error exceeds twice the noise ``floor``."""
    ref_dt = REFERENCE_FACTOR * dt0
    dt_rows = [r for r in rows if r["group"] in ("dt", "reference")]
    far = [r for r in dt_rows if r["dt"] >= 4 * ref_dt * (1 - 1e-9)]
    h, hf = [r["dt"] for r in dt_rows], [r["dt"] for r in far]
    return {
        "energy": fitted_order(h, [r["energy_rms"] for r in dt_rows]),
        "position": fitted_order(hf, [r["position_error"] for r in far], ref_dt),
        "early_temperature": fitted_order(hf, [r["early_temperature_error"] for r in far],
                                          ref_dt),
        "observable": fitted_order(
            hf, [r["observable_error"] if r["observable_error"] > 2 * floor
                 else math.nan for r in far], ref_dt),
    }
