"""The readable stdout table of ``granmd analyze``: one block per file, then the Beverloo fit."""

from __future__ import annotations


def _num(value, err=None, fmt=".5g") -> str:
    if value is None:
        return "—"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, int) and err is None:
        return str(value)  # a count: every digit, never 1e+05
    text = format(value, fmt)
    return f"{text} ± {err:.2g}" if err is not None else text


def _rows(rows) -> list[str]:
    width = max(len(label) for label, _ in rows)
    return [f"  {label:<{width}}  {value}" for label, value in rows]


def file_block(result: dict) -> str:
    """The table of one file's ``result`` (see :mod:`granmd.analysis.report`)."""
    s = result["summary"]
    lines = [f"== {result['file']}  [{result['status']}]"]
    lines += [f"  note: {note}" for note in result["notes"]]
    rows = [("particles", _num(s["n_particles"])), ("density N/(Lx·Ly)", _num(s["density"])),
            ("steps", _num(s["steps"])), ("time", _num(s["time"])),
            ("final T", _num(s["final_temperature"])), ("final E", _num(s["final_total_energy"]))]
    rows += [(f"neighbours: {k}", _num(v)) for k, v in s["neighbor_builds"].items()]
    rows += [(f"counter: {k}", _num(v)) for k, v in s["counters"].items()]
    budget = s["budget"]
    if budget:
        rows += [(f"budget: {k}", _num(v)) for k, v in budget.items()]
    sizes = s.get("sizes")
    if sizes is not None:
        rows += _size_rows(sizes)
    lines += ["summary"] + _rows(rows)

    v = result["velocity"]
    lines.append(f"velocity (histograms: {v['source']}"
                 + (f", {v['frames']} frames" if v["source"] == "frames" else "")
                 + f"; measured T = {_num(v['temperature'])})")
    rows = []
    for name in ("vx", "vy"):
        fit = v[name]
        if fit is None:
            rows.append((name, "no fit"))
            continue
        rows.append((name, f"σ = {_num(fit['sigma'], fit['sigma_err'])}  w = 2σ = {_num(fit['w'])}  "
                           f"⟨v⟩ = {_num(fit['mean'], fit['mean_err'])}  "
                           f"A = {_num(fit['A'], fit['A_err'])}  p0 = {_num(fit['p0'], fit['p0_err'])}  "
                           f"R² = {_num(fit['r2'], fmt='.4f')}  σ²/T = {_num(fit['sigma2_over_T'], fmt='.4f')}"))
    if v["speed"] is not None:
        mb = v["speed"]["maxwell_boltzmann"]
        rows.append(("speed vs 2D MB", f"TV distance = {_num(mb['total_variation'], fmt='.4f')}  "
                                       f"R² = {_num(mb['r2'], fmt='.4f')}  ⟨s⟩ = {_num(mb['mean_speed'])}"
                                       f" (MB {_num(mb['mean_speed_mb'])})"))
    lines += _rows(rows)

    t = result["temperature"]
    lines.append("temperature")
    lines += _rows([("T0", _num(t["T0"])), ("final T", _num(t["final"])),
                    ("t at 50 % of T0", "not reached" if t["t_50pct"] is None else _num(t["t_50pct"])),
                    ("t at 10 % of T0", "not reached" if t["t_10pct"] is None else _num(t["t_10pct"])),
                    ("Haff τ", _num(t["haff_tau"], t["haff_tau_err"])),
                    ("Haff T0", _num(t["haff_T0"], t["haff_T0_err"])),
                    ("Haff R² (log T)", _num(t["haff_r2"], fmt=".4f"))]
                   + ([("Haff τ of hard-disk theory T(t)", _num(t["haff_tau_theory"])),
                       ("fitted τ / theory", _num(t["haff_tau_over_theory"], fmt=".3f"))]
                      if t.get("haff_tau_theory") is not None else []))
    if result["silo"] is not None:
        f = result["silo"]
        lines.append("silo")
        unit = "⟨d⟩" if sizes is not None else "r_c"
        lines += _rows([(f"aperture D / {unit}", _num(f["aperture"])),
                        ("flow rate W", _num(f["flow_rate"], f["flow_rate_err"])),
                        ("R²", _num(f["r2"], fmt=".4f")),
                        ("fit window", f"{_num(f['t_from'])} … {_num(f['t_to'])}"),
                        ("grains drained", _num(f["drained"]))])
    if result.get("shear") is not None:
        lines += shear_rows(result["shear"])
    if result.get("drum") is not None:
        from granmd.analysis.drum import drum_rows

        lines += drum_rows(result["drum"])
    if result.get("clogging") is not None:
        lines += clogging_rows(result["clogging"])
    if result.get("fields") is not None:
        lines += _field_rows(result["fields"])
    if result.get("dynamics") is not None:
        lines += dynamics_rows(result["dynamics"])
    return "\n".join(lines)


def dynamics_rows(d: dict) -> list[str]:
    """The block of the grains' dynamics (``--dynamics``): per group D, the exponent, α₂ at
    the fit window's end, D_GK, T, a₂, a₃; the temperature ratios."""
    lines = [f"dynamics ({d['frames']} frames, every {d['every']}, t = {_num(d['t_from'])} … "
             f"{_num(d['t_to'])}; errors: jackknife)"]
    msd, vacf, vel = d["msd"], d["vacf"], d["velocity"]
    rows = []
    if msd is not None:
        rows.append(("MSD fit window", f"{_num(msd['fit_from'], fmt='.4g')} … "
                                       f"{_num(msd['fit_to'], fmt='.4g')} τ "
                                       f"({msd['fit_lags']} lags)"))
    for name, g in vel["groups"].items():
        label = "" if name == "all" else f" [{name}]"
        if msd is not None:
            m = msd["groups"][name]
            a2 = [a for a, t in zip(m["alpha2"], msd["lag_time"]) if t <= msd["fit_to"]]
            a2e = m["alpha2_err"][len(a2) - 1] if a2 else None
            rows += [(f"D (MSD = 4Dt){label}", _num(m["D"], m["D_err"])),
                     (f"MSD exponent{label}", _num(m["exponent"], m["exponent_err"], ".3g")),
                     (f"α₂ at the fit's end{label}", _num(a2[-1] if a2 else None, a2e, ".3g"))]
        v = vacf["groups"][name]
        rows += [(f"D Green–Kubo{label}", _num(v["D_green_kubo"], v["D_green_kubo_err"])),
                 (f"T{label}", _num(g["temperature"], g["temperature_err"])),
                 (f"Sonine a₂, a₃{label}", f"{_num(g['a2'], g['a2_err'], '.3g')}, "
                                          f"{_num(g['a3'], g['a3_err'], '.3g')}")]
    for pair, r in vel["temperature_ratios"].items():
        rows.append((f"T ratio {pair}", _num(r["ratio"], r["ratio_err"], ".4g")))
    return lines + _rows(rows)


def shear_rows(h: dict) -> list[str]:
    """The ``shear`` section of one file (granmd.analysis.rheology)."""
    lines = [f"shear (γ̇ = {_num(h['rate'])}; steady window t = {_num(h['t_from'])} … "
             f"{_num(h['t_to'])}, {h['window']}, strain {_num(h['strain'], fmt='.3g')} of "
             f"{_num(h['total_strain'], fmt='.3g')}; {h['rows']} rows, {h['frames']} frames)"]
    rows = [("shear stress τ = −Π_yx", _num(h["tau"], h["tau_err"])),
            ("pressure P = (Π_xx + Π_yy)/2", _num(h["pressure"], h["pressure_err"])
             + (f"  (imposed P_yy = {_num(h['imposed_pressure'])}: "
                f"{_num(h['pressure_yy'], h['pressure_yy_err'])})"
                if h["imposed_pressure"] else "")),
            ("friction μ = τ/P", _num(h["mu"], h["mu_err"])),
            ("inertial number I", _num(h["inertial_number"], h["inertial_number_err"])
             + f"  (⟨d⟩ = {_num(h['mean_diameter'], fmt='.4g')}, "
               f"ρ_p = {_num(h['grain_density'], fmt='.4g')})"),
            ("area fraction φ", _num(h["area_fraction"], h["area_fraction_err"])),
            ("granular temperature", _num(h["granular_temperature"],
                                          h["granular_temperature_err"])),
            ("N₁ = Π_xx − Π_yy", _num(h["normal_stress_difference"],
                                      h["normal_stress_difference_err"]))]
    if h.get("coordination") is not None:
        rows.append(("coordination number Z", f"{_num(h['coordination'], h['coordination_err'])}"
                                              f"  ({_num(100 * h['no_contact_fraction'], fmt='.3g')}"
                                              f" % of the grains without a contact)"))
    p = h.get("profile")
    if p is not None:
        away = _num(p["max_deviation_over_range"], fmt=".3g")
        rows.append(("profile u_x(y): slope", f"{_num(p['slope'], p['slope_err'])} = "
                                              f"{_num(p['slope_over_rate'], fmt='.4f')} γ̇, "
                                              f"R² = {_num(p['r2'], fmt='.4f')}, largest "
                                              f"departure {away} of γ̇L_y"))
    return lines + _rows(rows)


def rheology_block(rheology: dict) -> str:
    """μ(I) and φ(I) across sheared files, and their fits (granmd.analysis.mu_of_i)."""
    f = rheology
    lines = ["== Rheology: μ(I) and φ(I) across the sheared files"]
    lines += _rows([(f"I = {_num(r['inertial_number'], fmt='.4g')}",
                     f"μ = {_num(r['mu'], r['mu_err'])}  "
                     f"φ = {_num(r['area_fraction'], r['area_fraction_err'])}")
                    for r in f["table"]])
    lines += _rows([("μ_s + (μ₂ − μ_s)/(I₀/I + 1): μ_s", _num(f["mu_s"], f["mu_s_err"])),
                    ("μ_s + (μ₂ − μ_s)/(I₀/I + 1): μ₂", _num(f["mu_2"], f["mu_2_err"])),
                    ("μ_s + (μ₂ − μ_s)/(I₀/I + 1): I₀", _num(f["I_0"], f["I_0_err"])),
                    ("μ(I): R²", _num(f["mu_r2"], fmt=".4f")),
                    ("φ_max − a I: φ_max", _num(f["phi_max"], f["phi_max_err"])),
                    ("φ_max − a I: a", _num(f["a"], f["a_err"])),
                    ("φ(I): R²", _num(f["phi_r2"], fmt=".4f"))])
    return "\n".join(lines)


def clogging_rows(c: dict) -> list[str]:
    """The ``clogging`` section of one file (granmd.analysis.clogging)."""
    tail, dur = c["tail"], c["clog_duration"]
    lines = [f"clogging (a clog: no exit for ≥ {_num(c['clog_time'])} τ)"]
    rows = [("exits", _num(c["exits"])),
            ("clogs", f"{_num(c['clogs'])}" + (f" (the last still open after "
                                               f"{_num(c['open_clog'])} τ)"
                                               if c["open_clog"] is not None else "")),
            ("complete avalanches", _avalanches(c)),
            ("mean avalanche size ⟨s⟩", _num(c["mean_size"], c["mean_size_err"])),
            ("sizes: median, std, max", f"{_num(c['size_median'])}, {_num(c['size_std'])}, "
                                        f"{_num(c['size_max'])}"),
            (f"exponential tail s ≥ {tail['from']}",
             f"λ = {_num(tail['decay_length'], tail['decay_length_err'])}, "
             f"p = 1 − e^(−1/λ) = {_num(tail['p_clog'])} ({tail['samples']} avalanches)"),
            ("clog duration (closed)", f"mean {_num(dur['mean'])}, median {_num(dur['median'])}, "
                                       f"{_num(dur['min'])} … {_num(dur['max'])} τ"),
            ("flow rate in avalanches", _num(c["flow_rate"], c["flow_rate_err"]))]
    b = c.get("blasts")
    if b is not None:
        rows.append(("unclogging blasts", f"{_num(b['blasts'])} in the run; in the window "
                                          f"{_num(b['blasts_with_grains'])} kicked "
                                          f"{_num(b['grains_kicked'])} grains with "
                                          f"{_num(b['energy'])} ε"))
    return lines + _rows(rows)


def _avalanches(c: dict) -> str:
    """How many avalanches are complete, and which exits are left out (only with a clog: without
    one, every exit belongs to the one flow that never stopped)."""
    if not c["clogs"]:
        return f"{_num(c['avalanches'])} (no clog: the {_num(c['exits'])} exits are one flow)"
    return (f"{_num(c['avalanches'])} (left out: {c['incomplete_first']} exits before the first "
            f"clog, {c['incomplete_last']} after the last)")


def _field_rows(f: dict) -> list[str]:
    """The block of the coarse-grained fields (``--fields``)."""
    g, c, m = f["grid"], f["cg"], f["means"]
    lines = [f"fields ({f['frames']} frames, t = {_num(f['t_from'])} … {_num(f['t_to'])})"]
    rows = [("grid", f"{g['nx']} × {g['ny']} nodes, spacing {_num(g['spacing_x'], fmt='.4g')} × "
                     f"{_num(g['spacing_y'], fmt='.4g')} σ"),
            ("CG function", f"Gaussian, w = {_num(c['width'], fmt='.4g')} σ, cut at "
                            f"{_num(c['cutoff'], fmt='.4g')} σ; line integral: "
                            f"{c['line_nodes']}-point Gauss–Legendre"),
            ("box mean n, ν", f"{_num(m['number_density'])} /σ², {_num(m['area_fraction'])}"),
            ("box mean P (kinetic + contact)", f"{_num(m['pressure'])} = "
                                               f"{_num(m['kinetic_pressure'])} + "
                                               f"{_num(m['contact_pressure'])} ε/σ²"),
            ("virial pressure of the frames", _num(f["virial_pressure"])),
            ("box mean T, Z", f"{_num(m['temperature'])} ε, {_num(m['coordination'])}")]
    grad = f.get("mean_velocity_gradient")
    if grad is not None:
        rows.append(("box mean ∂V_x/∂x, ∂V_x/∂y", f"{_num(grad[0][0])}, {_num(grad[0][1])} /τ"))
        rows.append(("box mean ∂V_y/∂x, ∂V_y/∂y", f"{_num(grad[1][0])}, {_num(grad[1][1])} /τ"))
    a = f.get("aperture")
    if a is not None:
        rows += [("outlet: v_c", _num(a["v_c"], a["v_c_err"])),
                 ("outlet: ν_c, 1/ν", f"{_num(a['nu_c'], a['nu_c_err'])}, "
                                     + ("0 (at the fit's bound: a flat profile)"
                                        if a["inverse_exponent"] == 0.0 else
                                        _num(a["inverse_exponent"], a["inverse_exponent_err"]))),
                 ("outlet: ∫n·v dx, from the fits", f"{_num(a['flux_from_profiles'])}, "
                                                   f"{_num(a.get('flow_rate_from_fits'))} "
                                                   f"grains/τ")]
    return lines + _rows(rows)


def _size_rows(sizes: dict) -> list[tuple[str, str]]:
    """The summary rows of a file of grains of several sizes (``summary.sizes``)."""
    rows = [("grain sizes", f"{sizes['sizes']}, d = {_num(sizes['diameter_min'])} … "
                            f"{_num(sizes['diameter_max'])} σ, number mean ⟨d⟩ = "
                            f"{_num(sizes['diameter_mean'])} σ")]
    for row in sizes["table"] or []:
        mass = "" if row["mass"] is None else f", m = {_num(row['mass'])}"
        rows.append((f"  d = {_num(row['diameter'])}",
                     f"{row['grains']} grains ({_num(100 * row['fraction'], fmt='.3g')} %){mass}"))
    rule = sizes["mass_rule"]
    if rule == "equal":
        text = f"equal, m = {_num(sizes['mass_min'])}"
    elif rule == "power law":
        text = (f"m = (d/{_num(sizes['mass_unit_diameter'])})^{_num(sizes['mass_exponent'], fmt='g')}"
                f", {_num(sizes['mass_min'])} … {_num(sizes['mass_max'])}")
    else:
        text = f"per grain (no power law of d), {_num(sizes['mass_min'])} … {_num(sizes['mass_max'])}"
    rows.append(("grain masses", text))
    return rows


def beverloo_block(beverloo: dict) -> str:
    """Flow rate against aperture and the two Beverloo fits."""
    lines = ["== Beverloo: flow rate W against aperture D (grain diameters)"]
    lines += [f"  note: {note}" for note in beverloo.get("notes", ())]
    lines += _rows([(f"D = {_num(row['aperture'])}", f"W = {_num(row['flow_rate'], row['flow_rate_err'])}")
                    for row in beverloo["table"]])
    lines += _rows([("W = C(D−k)^(3/2): C", _num(beverloo["C"], beverloo["C_err"])),
                    ("W = C(D−k)^(3/2): k", _num(beverloo["k"], beverloo["k_err"])),
                    ("W = C(D−k)^β: β", _num(beverloo["beta"], beverloo["beta_err"])),
                    ("W = C(D−k)^β: C", _num(beverloo["free_C"], beverloo["free_C_err"])),
                    ("W = C(D−k)^β: k", _num(beverloo["free_k"], beverloo["free_k_err"]))])
    return "\n".join(lines)
