"""The results of a sweep as pandas tables, and the Beverloo fit across its apertures.

``points_frame``: one row per point — its grid values, what was done (``action``, ``status``,
``seconds``, ``error``) and every number of ``granmd analyze --json`` of its file, flattened with
dotted column names (``silo.flow_rate``, ``summary.final_temperature``, ``velocity.vx.sigma``...).

``beverloo_fits``: for a sweep over ``silo.aperture`` (or a ``[hopper]``'s ``hopper.outlet``, so
a grid over ``hopper.half_angle`` gets one fit per angle), the finished points are grouped by every
other grid key except ``run.seed``; in each group the flow rates of the seeds of one aperture are
averaged, with the standard error of the mean from their spread (std/√n, ddof = 1) as the error
(a single seed keeps its own fit error, a lower bound: the samples are correlated in time), and
:class:`~granmd.analysis.beverloo.BeverlooFit` fits W(D) across the apertures of the group. For
points of grains of several sizes (``summary.sizes`` in their analysis) D is counted in
number-mean diameters ⟨d⟩, and the fit's ``notes`` say so
(:func:`~granmd.analysis.beverloo.unit_notes`).

``clogging_fits``: for the same groups, the mean avalanche size ⟨s⟩ of each aperture over the
complete avalanches of all its seeds pooled (the mean of the union; its error std/√n from the
pooled spread, since avalanches are independent) and the fit ⟨s⟩ = A(D_c − D)^(−γ) across the
apertures (:class:`~granmd.analysis.clogging.CriticalApertureFit`, Zuriguel et al. 2005).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

APERTURE, SEED = "silo.aperture", "run.seed"
#: The keys a sweep's apertures may be swept by: the silo's, or a [hopper]'s outlet.
APERTURES = (APERTURE, "hopper.outlet")


def aperture_key(keys) -> str | None:
    """The aperture key among a sweep's ``keys`` (None: no aperture is swept)."""
    return next((k for k in APERTURES if k in keys), None)
FLOW, FLOW_ERR = "silo.flow_rate", "silo.flow_rate_err"
SIZES, MEAN_DIAMETER = "summary.sizes.sizes", "summary.sizes.diameter_mean"
MEAN_S, MEAN_S_ERR, AVALANCHES, S_STD = ("clogging.mean_size", "clogging.mean_size_err",
                                         "clogging.avalanches", "clogging.size_std")


def _flat(value, prefix: str, out: dict) -> dict:
    if isinstance(value, dict):
        for key, v in value.items():
            _flat(v, f"{prefix}.{key}" if prefix else key, out)
    elif isinstance(value, (list, tuple)):
        out[prefix] = "; ".join(str(v) for v in value)
    else:
        out[prefix] = value
    return out


def points_frame(keys: list[str], points, outcomes) -> pd.DataFrame:
    """The table of every point (``points`` and ``outcomes`` in the same order)."""
    rows = []
    for point, outcome in zip(points, outcomes):
        row = {key: point.values.get(key) for key in keys}
        row.update(file=point.file_name, action=outcome.action, status=outcome.status,
                   seconds=round(outcome.seconds, 2), worker=outcome.worker, error=outcome.error)
        if outcome.result is not None:
            result = {k: v for k, v in outcome.result.items() if k not in ("file", "status")}
            row.update(_flat(result, "", {}))
        rows.append(row)
    return pd.DataFrame(rows)


#: Columns of the printed table after the grid values, when present.
SHOWN = ("action", "status", "seconds", "summary.steps", "summary.final_temperature",
         FLOW, FLOW_ERR, "silo.r2", "silo.drained", "clogging.clogs", AVALANCHES, MEAN_S,
         MEAN_S_ERR, "shear.strain", "shear.inertial_number", "shear.mu", "shear.mu_err",
         "shear.area_fraction", "shear.area_fraction_err")


def printed(frame: pd.DataFrame, keys: list[str]) -> str:
    """The compact table printed at the end of a sweep (every column is in the CSV)."""
    columns = list(keys) + [c for c in SHOWN if c in frame.columns]
    shown = frame[columns].copy()
    shown.columns = [c.split(".", 1)[1] if c not in keys and c.startswith(("silo.", "summary."))
                     else c for c in columns]
    shown = shown.rename(columns={MEAN_S: "<s>", MEAN_S_ERR: "<s>_err",
                                  "clogging.clogs": "clogs", AVALANCHES: "avalanches",
                                  "shear.strain": "strain", "shear.inertial_number": "I",
                                  "shear.mu": "μ", "shear.mu_err": "μ_err",
                                  "shear.area_fraction": "φ", "shear.area_fraction_err": "φ_err"})
    return shown.to_string(index=False, na_rep="—", float_format=lambda v: f"{v:.5g}")


@dataclass
class BeverlooGroup:
    """The Beverloo fit of one group of points (``group``: the other grid keys' values)."""

    group: dict
    table: pd.DataFrame  # aperture, seeds, flow_rate, flow_rate_std, flow_rate_err
    fit: dict  # BeverlooFit.as_dict(), NaN as None

    def as_dict(self) -> dict:
        return {"group": self.group, "beverloo": self.fit,
                "table": self.table.to_dict(orient="records")}


def _averaged(rows: pd.DataFrame, key: str) -> pd.DataFrame:
    out = []
    for aperture, part in rows.groupby(key, sort=True):
        w = part[FLOW].to_numpy(float)
        n = len(w)
        std = float(np.std(w, ddof=1)) if n > 1 else math.nan
        err = std / math.sqrt(n) if n > 1 else float(part[FLOW_ERR].iloc[0])
        out.append({"aperture": float(aperture), "seeds": n, "flow_rate": float(w.mean()),
                    "flow_rate_std": std, "flow_rate_err": err})
    return pd.DataFrame(out, columns=["aperture", "seeds", "flow_rate", "flow_rate_std",
                                      "flow_rate_err"])


def _aperture_groups(frame: pd.DataFrame, keys: list[str], measured: str):
    """The finished points with ``measured`` known, grouped by the swept keys other than
    the aperture and the seed: (that group's key → value, its rows) each."""
    done = frame[(frame["action"] != "failed") & (frame["action"] != "invalid")
                 & frame[measured].notna()]
    others = [k for k in keys if k not in (aperture_key(keys), SEED)]
    groups = done.groupby(others, sort=False, dropna=False) if others else [((), done)]
    for values, rows in groups:
        values = values if isinstance(values, tuple) else (values,)
        yield dict(zip(others, values)), rows


def beverloo_fits(frame: pd.DataFrame, keys: list[str]) -> list[BeverlooGroup]:
    """The Beverloo fit of each group of finished silo points over ``silo.aperture``."""
    from granmd.analysis.beverloo import BeverlooFit
    from granmd.analysis.report import finite_or_none

    key = aperture_key(keys)
    if key is None or FLOW not in frame.columns:
        return []
    fits = []
    for group, rows in _aperture_groups(frame, keys, FLOW):
        table = _averaged(rows, key)
        fit = BeverlooFit().compute(table["aperture"], table["flow_rate"], table["flow_rate_err"])
        result = finite_or_none(fit.as_dict())
        notes = _unit_notes(rows)
        if notes:
            result["notes"] = notes
        fits.append(BeverlooGroup(group, table, result))
    return fits


def _unit_notes(rows: pd.DataFrame) -> list[str]:
    """The fit's notes on the aperture's unit, from the points' ``summary.sizes`` (present only
    for grains of several sizes; the mean diameters are compared when every point has one)."""
    from granmd.analysis.beverloo import unit_notes

    if SIZES not in rows.columns:
        return []
    mixture = rows[SIZES].notna().to_list()
    units = rows[MEAN_DIAMETER].to_list() if all(mixture) else None
    return unit_notes(mixture, units)


def beverloo_text(group: BeverlooGroup) -> str:
    """The fit as ``granmd analyze`` prints it, with how the flow rates were averaged."""
    from granmd.analysis.table import beverloo_block

    head = ", ".join(f"{k} = {v}" for k, v in group.group.items())
    seeds = sorted(set(group.table["seeds"]))
    how = (f"mean of {'/'.join(map(str, seeds))} seed(s) per aperture; error: standard error "
           f"of the mean from the spread" if max(seeds, default=1) > 1 else
           "one seed per aperture; error: the flow-rate fit's (a lower bound)")
    lines = [beverloo_block(group.fit), f"  ({how})"]
    if head:
        lines.insert(0, f"-- {head}")
    if len(group.table) < 3:
        lines.append(f"  (the fits need at least 3 apertures, 4 for the free exponent; "
                     f"{len(group.table)} finished)")
    return "\n".join(lines)


@dataclass
class CloggingGroup:
    """The ⟨s⟩(D) table and fit of one group of points (``group``: the other grid keys)."""

    group: dict
    table: pd.DataFrame  # aperture, seeds, avalanches, mean_size, mean_size_err
    fit: dict  # CriticalApertureFit.as_dict(), NaN as None

    def as_dict(self) -> dict:
        return {"group": self.group, "critical_aperture": self.fit,
                "table": self.table.to_dict(orient="records")}


def _pooled(rows: pd.DataFrame, key: str) -> pd.DataFrame:
    out = []
    for aperture, part in rows.groupby(key, sort=True):
        n = part[AVALANCHES].fillna(0).to_numpy(float)
        m = part[MEAN_S].to_numpy(float)
        sd = part[S_STD].to_numpy(float) if S_STD in part else np.full(n.shape, math.nan)
        use = n > 0
        total = float(n[use].sum())
        mean = float((n[use] * m[use]).sum() / total) if total else math.nan
        # the pooled variance of the union: within-seed sums of squares plus between-seed ones
        ss = float(np.nansum((n[use] - 1) * np.nan_to_num(sd[use]) ** 2)
                   + (n[use] * (m[use] - mean) ** 2).sum()) if total else math.nan
        err = math.sqrt(ss / (total - 1) / total) if total > 1 else math.nan
        out.append({"aperture": float(aperture), "seeds": int(len(part)),
                    "avalanches": int(total), "mean_size": mean, "mean_size_err": err})
    return pd.DataFrame(out, columns=["aperture", "seeds", "avalanches", "mean_size",
                                      "mean_size_err"])


def clogging_fits(frame: pd.DataFrame, keys: list[str]) -> list[CloggingGroup]:
    """The ⟨s⟩(D) table and critical-aperture fit of each group of finished silo points."""
    from granmd.analysis.clogging import CriticalApertureFit
    from granmd.analysis.report import finite_or_none

    key = aperture_key(keys)
    if key is None or MEAN_S not in frame.columns:
        return []
    fits = []
    for group, rows in _aperture_groups(frame, keys, AVALANCHES):
        table = _pooled(rows, key)
        fit = CriticalApertureFit().compute(table["aperture"], table["mean_size"],
                                            table["mean_size_err"])
        fits.append(CloggingGroup(group, table, finite_or_none(fit.as_dict())))
    return fits


def clogging_text(group: CloggingGroup) -> str:
    """The ⟨s⟩ table and the fit ⟨s⟩ = A(D_c − D)^(−γ), as the sweep prints them."""
    from granmd.analysis.table import _num, _rows

    head = ", ".join(f"{k} = {v}" for k, v in group.group.items())
    f = group.fit
    lines = ["== Clogging: mean avalanche size ⟨s⟩ against aperture D (seeds pooled)"]
    if head:
        lines.insert(0, f"-- {head}")
    from granmd.analysis.report import finite_or_none

    rows = [finite_or_none(r) for r in group.table.to_dict(orient="records")]
    lines += _rows([(f"D = {_num(r['aperture'])}",
                     f"⟨s⟩ = {_num(r['mean_size'], r['mean_size_err'])}  "
                     f"({r['avalanches']} avalanches, {r['seeds']} seed(s))") for r in rows])
    lines += _rows([("⟨s⟩ = A(D_c − D)^(−γ): D_c", _num(f["d_c"], f["d_c_err"])),
                    ("⟨s⟩ = A(D_c − D)^(−γ): γ", _num(f["gamma"], f["gamma_err"])),
                    ("⟨s⟩ = A(D_c − D)^(−γ): A", _num(f["A"], f["A_err"])),
                    ("R² of ln⟨s⟩", _num(f["r2"], fmt=".4f"))])
    if f.get("resolved") is False:
        lines.append("  (D_c is not resolved: its error exceeds its distance beyond the largest "
                     "aperture; over these apertures ⟨s⟩ grows like an exponential of D)")
    finite = int(group.table["mean_size"].notna().sum())
    if finite < 4:
        lines.append(f"  (the fit needs ⟨s⟩ at 4 apertures at least; {finite} have one)")
    return "\n".join(lines)
