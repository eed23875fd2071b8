"""The self-similar outlet profiles of a 2D silo (A. Janda, I. Zuriguel and D. Maza, Phys. Rev.
Lett. 108, 248001 (2012)), fitted to coarse-grained profiles across the aperture of width D,
x measured from its centre::

    v(x) = v_c·√(1 − (2x/D)²)                vertical speed
    ν(x) = ν_c·(1 − (2x/D)²)^(1/ν_exp)       area (packing) fraction

D is the aperture (fixed), v_c by linear least squares, ν_c and q = 1/ν_exp by ``curve_fit``
with 0 ≤ q ≤ 20 (q = 0: a flat profile; errors are the fits' standard errors, R² their
coefficients of determination), over the nodes inside the aperture (−D/2 < x < D/2), where the
profile is defined. The flux the fits imply, ∫ν v dx over the aperture =
ν_c v_c (D/2) B(½, 1/ν_exp + 3/2), divided by the mean grain area, is a flow rate in grains per τ
(exact for grains of one size) to set beside the silo count's.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import beta as beta_function

from granmd.analysis.fitting import fit, r_squared

#: The range the inverse exponent 1/ν_exp is fitted in (0: a flat profile); a fit that runs to
#: the upper end is no fit.
INVERSE_EXPONENT_MAX = 20.0
#: Below this 1/ν_exp the profile is flat to fit precision: ν_exp is reported as None (∞).
FLAT = 1e-3


def speed_profile(x, v_c, width):
    """v_c·√(1 − (2x/D)²) (0 outside the aperture)."""
    u = 1.0 - (2.0 * np.asarray(x, float) / width) ** 2
    return v_c * np.sqrt(np.clip(u, 0.0, None))


def fraction_profile(x, nu_c, inverse_exponent, width):
    """ν_c·(1 − (2x/D)²)^(1/ν_exp) (0 outside the aperture), given 1/ν_exp."""
    u = np.clip(1.0 - (2.0 * np.asarray(x, float) / width) ** 2, 0.0, None)
    return nu_c * u ** inverse_exponent


def janda_fits(x, speed, fraction, width) -> dict:
    """Both fits (keys ``v_c, v_c_err, speed_r2, nu_c, nu_c_err, inverse_exponent,
    inverse_exponent_err, nu_exp, fraction_r2, flow_rate_fit_area``). The area fraction is
    fitted with q = 1/ν_exp in [0, INVERSE_EXPONENT_MAX], so a flat profile is the fit q = 0
    (``nu_exp`` None, infinite, when q < FLAT); a fit that cannot be made gives None values (and
    ``fraction_note`` says why)."""
    x, speed, fraction = (np.asarray(a, float) for a in (x, speed, fraction))
    keep = (np.abs(x) < 0.5 * width) & np.isfinite(speed) & np.isfinite(fraction)
    out = dict.fromkeys(("v_c", "v_c_err", "speed_r2", "nu_c", "nu_c_err", "inverse_exponent",
                         "inverse_exponent_err", "nu_exp", "fraction_r2", "flow_rate_fit_area"))
    if np.count_nonzero(keep) < 4:
        return out
    xs, vs, fs = x[keep], speed[keep], fraction[keep]
    shape = speed_profile(xs, 1.0, width)
    v_c = float(np.sum(vs * shape) / np.sum(shape * shape))
    resid = vs - v_c * shape
    dof = max(len(xs) - 1, 1)
    out["v_c"] = v_c
    out["v_c_err"] = float(math.sqrt(np.sum(resid**2) / dof / np.sum(shape * shape)))
    out["speed_r2"] = r_squared(vs, v_c * shape)
    if np.all(fs <= 0.0):
        return out
    try:
        (nu_c, q), (nu_c_err, q_err) = fit(
            lambda xx, a, e: fraction_profile(xx, a, e, width), xs, fs,
            p0=(float(np.max(fs)), 0.5), bounds=((0.0, 0.0), (np.inf, INVERSE_EXPONENT_MAX)))
    except (RuntimeError, ValueError) as err:
        out["fraction_note"] = f"no fit of the area fraction ({err})"
        return out
    if q > 0.99 * INVERSE_EXPONENT_MAX:
        out["fraction_note"] = (f"the inverse exponent ran to its bound ({q:.3g}): the area "
                                f"fraction across the outlet is not of the self-similar form")
        return out
    if q < FLAT:  # at the lower bound: said, and reported as the bound itself
        out["fraction_note"] = (f"the inverse exponent 1/ν ran to its lower bound 0 ({q:.2g}): "
                                f"the area fraction is flat across the outlet (ν infinite)")
        q = 0.0
    out.update(nu_c=float(nu_c), nu_c_err=float(nu_c_err), inverse_exponent=float(q),
               inverse_exponent_err=float(q_err), nu_exp=1.0 / q if q > FLAT else None,
               fraction_r2=r_squared(fs, fraction_profile(xs, nu_c, q, width)))
    out["flow_rate_fit_area"] = float(nu_c * v_c * 0.5 * width * beta_function(0.5, q + 1.5))
    return out
