"""The 2D equations of LAMMPS ``pair_style granular`` (22 Jul 2025) for one pair of disks, by
hand in Python floats: the reference that the isolated-pair experiments of
``lammps_granular.py`` are checked against, and the law granmd's contact kernel must follow.

Geometry (i, j two disks of radii a_i, a_j, masses m_i, m_j): r = |x_i − x_j|,
n̂ = (x_i − x_j)/r (full-step positions), t̂ = ẑ × n̂ = (−n_y, n_x), δ = a_i + a_j − r (contact
while δ > 0), R_eff = a_i a_j/(a_i + a_j), m_eff = m_i m_j/(m_i + m_j), and
v_n = (v_i − v_j)·n̂, v_t = (v_i − v_j)·t̂ − (a_i ω_i + a_j ω_j) (the full radii as arms),
v_roll = R_eff (ω_i − ω_j) (the t̂ component of R_eff (ω_i − ω_j) ẑ × n̂).

Normal: hooke F_ne = k_n δ; hertz F_ne = k_n a δ with the contact radius a = √(δ R_eff).
Damping F_nd = −γ_n v_n with γ_n from ``damping``: velocity γ_n = the number given;
coeff_restitution (hooke) γ_n = −2 ln e/√(π² + ln² e)·√(m_eff F_ne/δ) (= √(m_eff k_n) for hooke);
tsuji γ_n = α(e)·√(m_eff F_ne/δ) (no factor √2 in this build), α the polynomial of Marshall
(2009), eq. 53.
F_n = F_ne + F_nd; ``limit_damping``: F_n = max(F_n, 0). F_n,crit = |F_n|.

Tangential, history ξ (the t̂ component of LAMMPS's history vector): where the history is
updated (every step, not the setup of a run), first ξ += v_t dt; then
F_t = −k ξ − γ_t v_t, k = k_t (linear_history) or k_t·a (mindlin), γ_t = x_γt γ_n; if
|F_t| > μ F_n,crit: ξ ≠ 0 → F_t = μ F_n,crit·sign(F_t), ξ = −(F_t + γ_t v_t)/k; ξ = 0 → F_t = 0.
(The cap and its rescaling of ξ apply in a setup evaluation too.)

Rolling (sds k_r γ_r μ_r), history ξ_r: ξ_r += v_roll dt where updated; F_r = −k_r ξ_r − γ_r v_roll;
if |F_r| > μ_r F_n,crit: ξ_r ≠ 0 → F_r = μ_r F_n,crit·sign(F_r), ξ_r = −(F_r + γ_r v_roll)/k_r;
ξ_r = 0 → F_r = 0.

Force on i: F_n n̂ + F_t t̂ (on j the opposite). Torques (z): τ_i = −(a_i − δ/2)·F_t + R_eff F_r,
τ_j = −(a_j − δ/2)·F_t − R_eff F_r (the arm of the tangential force is the distance to the
middle of the overlap; the rolling force only torques).

Integrator (``fix nve/sphere disc``, I = ½ m a²): v += (dt/2) F/m, ω += (dt/2) τ/I, x += dt v;
forces at the new x with these half-step v, ω (history updated); v += (dt/2) F/m, ω += (dt/2) τ/I.
Each ``run`` starts with a setup evaluation at the full-step x, v, ω (histories not updated, the
caps applied): a run split in two differs from one run wherever a force depends on v or ω.
"""

from __future__ import annotations

import math

import numpy as np

#: Marshall (2009) eq. 53: α(e) for the Tsuji damping, coefficients of e⁰ … e⁶.
MARSHALL_ALPHA = (1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218)


def marshall_alpha(e):
    """α(e) = Σ c_k e^k (Marshall 2009, eq. 53), the Tsuji damping's coefficient."""
    return sum(c * e ** k for k, c in enumerate(MARSHALL_ALPHA))


def restitution_factor(e):
    """−2 ln e/√(π² + ln² e): γ_n/√(m_eff k_n) of a linear spring–dashpot with restitution e."""
    le = math.log(e)
    return -2.0 * le / math.sqrt(math.pi * math.pi + le * le)


def normal_parts(model, delta, reff, meff):
    """``(F_ne, a, stiffness)`` where ``model`` = (normal, k_n, ...): the elastic normal force,
    the contact radius a = √(δ R_eff) and m_eff·F_ne/δ's stiffness F_ne/δ."""
    normal, kn = model["normal"], model["kn"]
    a = math.sqrt(delta * reff)
    fne = kn * delta if normal == "hooke" else kn * a * delta
    return fne, a, fne / delta


def damping_prefactor(model, meff, fne, delta):
    """γ_n of the pair (see the module docstring)."""
    if model.get("damping") is not None:
        return float(model["damping"])
    e = model["restitution"]
    s = math.sqrt(max(0.0, meff * fne / delta))
    if model["normal"] == "hooke":
        return restitution_factor(e) * s
    return marshall_alpha(e) * s


def _capped(f, hist, v, k, gamma, bound, zero_rule=True):
    """A history force −k ξ − γ v capped at ``bound``: ``(force, new ξ)``; ``zero_rule`` False
    caps a force with ξ = 0 like any other (the alternative that LAMMPS rules out)."""
    if abs(f) <= bound:
        return f, hist
    if hist == 0.0 and zero_rule:
        return 0.0, hist
    f = math.copysign(bound, f)
    return f, -(f + gamma * v) / k


def pair_force(xi, xj, vi, vj, wi, wj, ai, aj, mi, mj, hist, model, update=True):
    """One evaluation of the contact: ``(F_i (f_x, f_y), τ_i, τ_j, new history)``; ``hist`` =
    (ξ_t, ξ_r), ``update`` False for a run's setup evaluation. ``model``: dict with ``normal``
    ("hooke"/"hertz"), ``kn``, ``restitution`` or ``damping``, ``limit_damping``,
    ``tangential`` (None or (name, k_t, x_γt, μ)), ``rolling`` (None or ("sds", k_r, γ_r, μ_r)).
    No contact (δ ≤ 0): zero force, history reset to 0. In Python floats, component by component
    (one call per contact and step: numpy's overhead on 2-vectors was most of the time)."""
    dx, dy = float(xi[0]) - float(xj[0]), float(xi[1]) - float(xj[1])
    ai, aj, mi, mj, wi, wj = float(ai), float(aj), float(mi), float(mj), float(wi), float(wj)
    r = math.hypot(dx, dy)
    delta = ai + aj - r
    if delta <= 0.0:
        return (0.0, 0.0), 0.0, 0.0, (0.0, 0.0)
    ux, uy = float(vi[0]) - float(vj[0]), float(vi[1]) - float(vj[1])
    nx, ny = dx / r, dy / r
    if model.get("normal_at") == "half":  # the half-step normal of later LAMMPS versions
        hx, hy = dx - 0.5 * model["dt"] * ux, dy - 0.5 * model["dt"] * uy
        h = math.hypot(hx, hy)
        nx, ny = hx / h, hy / h
    tx, ty = -ny, nx
    vn = ux * nx + uy * ny
    vt = (ux * tx + uy * ty) - (ai * wi + aj * wj)
    reff, meff = ai * aj / (ai + aj), mi * mj / (mi + mj)
    fne, a, _ = normal_parts(model, delta, reff, meff)
    gn = damping_prefactor(model, meff, fne, delta)
    fn = fne - gn * vn
    if model.get("limit_damping") and fn < 0.0:
        fn = 0.0
    fncrit = abs(fne) if model.get("fncrit") == "elastic" else abs(fn)
    zero_rule = model.get("zero_rule", True)
    xt, xr = hist
    ft = 0.0
    if model.get("tangential") is not None:
        name, kt, xgt, mu = model["tangential"]
        k = kt * a if name == "mindlin" else kt
        gt = xgt * gn
        if update:
            xt = xt + vt * model["dt"]
        ft, xt = _capped(-k * xt - gt * vt, xt, vt, k, gt, mu * fncrit, zero_rule)
    fr = 0.0
    if model.get("rolling") is not None:
        _, kr, gr, mur = model["rolling"]
        vroll = reff * (wi - wj)
        if update:
            xr = xr + vroll * model["dt"]
        fr, xr = _capped(-kr * xr - gr * vroll, xr, vroll, kr, gr, mur * fncrit, zero_rule)
    force = (fn * nx + ft * tx, fn * ny + ft * ty)
    tau_i = -(ai - 0.5 * delta) * ft + reff * fr
    tau_j = -(aj - 0.5 * delta) * ft - reff * fr
    return force, tau_i, tau_j, (xt, xr)


def two_grains(x, v, w, radii, masses, model, steps, setup_update=False, runs=None):
    """Velocity Verlet of ``fix nve/sphere disc`` for an isolated pair (no box): the state
    after ``steps`` steps from a start with no history, ``(x, v, ω, F, τ, history)``. The steps
    are LAMMPS ``run`` commands of lengths ``runs`` (default one run); each begins with a setup
    evaluation of the forces at the full-step x, v, ω, the history not updated
    (``setup_update`` True updates it there; ``model["fncrit"] = "elastic"`` caps with |F_ne| in
    place of |F_n|, ``model["normal_at"] = "half"`` takes v_n, v_t, v_roll along the unit vector
    of x_i − x_j − ½dt(v_i − v_j), ``model["zero_rule"] = False`` caps a force with ξ = 0 at
    ±bound instead of 0: the alternatives that the experiments rule out)."""
    x, v, w = (np.array(x, float), np.array(v, float), np.array(w, float))
    m = np.asarray(masses, float)
    a = np.asarray(radii, float)
    inertia = 0.5 * m * a * a
    dt = model["dt"]
    hist = (0.0, 0.0)
    runs = [int(steps)] if runs is None else [int(k) for k in runs]
    if sum(runs) != int(steps):
        raise ValueError(f"runs {runs} do not add up to steps = {steps}")

    def forces(update):
        nonlocal hist
        f, ti, tj, hist = pair_force(x[0], x[1], v[0], v[1], w[0], w[1], a[0], a[1], m[0],
                                     m[1], hist, model, update)
        f = np.array(f)
        return np.array([f, -f]), np.array([ti, tj])

    f, tau = forces(setup_update)
    for k, run in enumerate(runs):
        if k > 0:
            f, tau = forces(setup_update)
        for _ in range(run):
            v += 0.5 * dt * f / m[:, None]
            x += dt * v
            w += 0.5 * dt * tau / inertia
            f, tau = forces(True)
            v += 0.5 * dt * f / m[:, None]
            w += 0.5 * dt * tau / inertia
    return x, v, w, f, tau, hist


def _forces(x, v, w, box, a, m, hist, model, update):
    """Forces, torques and the new histories of every contact of a periodic box (pairs i < j
    by a k-d tree; histories keyed by (i, j), dropped when a pair is out of contact); the loop
    over the pairs in Python floats."""
    from scipy.spatial import cKDTree  # noqa: PLC0415

    pts = np.mod(x, box)
    pts[pts >= box] -= box[np.nonzero(pts >= box)[1]]
    pairs = cKDTree(pts, boxsize=box).query_pairs(2.0 * float(a.max()), output_type="ndarray")
    xs, vs, ws, al, ml = x.tolist(), v.tolist(), w.tolist(), a.tolist(), m.tolist()
    lx, ly = float(box[0]), float(box[1])
    fx, fy, tau = [0.0] * len(xs), [0.0] * len(xs), [0.0] * len(xs)
    new = {}
    for i, j in pairs.tolist():
        i, j = (i, j) if i < j else (j, i)
        xi, xj = xs[i], xs[j]
        dx = xi[0] - xj[0]
        dx -= lx * round(dx / lx)
        dy = xi[1] - xj[1]
        dy -= ly * round(dy / ly)
        fi, ti, tj, h = pair_force(xi, (xi[0] - dx, xi[1] - dy), vs[i], vs[j], ws[i], ws[j],
                                   al[i], al[j], ml[i], ml[j], hist.get((i, j), (0.0, 0.0)),
                                   model, update)
        if al[i] + al[j] - math.hypot(dx, dy) > 0.0:
            new[(i, j)] = h
        fx[i] += fi[0]
        fy[i] += fi[1]
        fx[j] -= fi[0]
        fy[j] -= fi[1]
        tau[i] += ti
        tau[j] += tj
    return np.column_stack((fx, fy)), np.array(tau), new


def many_grains(x, v, w, box, radii, masses, model, steps):
    """:func:`two_grains` for disks in a periodic box ``(Lx, Ly)``: ``(x, v, ω, F, τ,
    histories)`` after ``steps`` steps (slow: one Python call per contact; a few steps of a
    thousand grains)."""
    x, v, w = (np.array(x, float), np.array(v, float), np.array(w, float))
    box = np.asarray(box, float)
    m = np.asarray(masses, float)
    a = np.asarray(radii, float)
    inertia = 0.5 * m * a * a
    dt = model["dt"]
    f, tau, hist = _forces(x, v, w, box, a, m, {}, model, False)
    for _ in range(int(steps)):
        v += 0.5 * dt * f / m[:, None]
        x += dt * v
        w += 0.5 * dt * tau / inertia
        f, tau, hist = _forces(x, v, w, box, a, m, hist, model, True)
        v += 0.5 * dt * f / m[:, None]
        w += 0.5 * dt * tau / inertia
    return x, v, w, f, tau, hist
