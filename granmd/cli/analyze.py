"""``granmd analyze``: a thin layer over :func:`granmd.analysis.batch.analyse_files` (and, with
``--fields``, :func:`granmd.analysis.batch.coarse_grain_files`)."""

from __future__ import annotations

import json
from pathlib import Path

import click


@click.command("analyze")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON (stable keys).")
@click.option("--csv", "csv_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path),
              help="Write the time series and histograms as CSV files into DIR.")
@click.option("--plots", "plots_dir", metavar="DIR",
              type=click.Path(file_okay=False, path_type=Path),
              help="Write PNG figures into DIR.")
@click.option("--from", "t_from", metavar="T", type=float, default=None,
              help="Analyse from time T on (also the start of the flow-rate fit, and of a "
                   "sheared run's steady window instead of the detected one); velocity "
                   "histograms are then recomputed from the stored frames.")
@click.option("--to", "t_to", metavar="T", type=float, default=None, help="Analyse up to time T.")
@click.option("--clogging", is_flag=True,
              help="Ask for the clogging statistics (silo files with an exit log get them "
                   "anyway): a file without them is then an error.")
@click.option("--clog-time", "clog_time", metavar="T", type=float, default=None,
              help="Least duration of a clog, in τ (default 5; implies --clogging; see the "
                   "clogging page of the manual for how the default was chosen).")
@click.option("--fields", "fields_dir", metavar="DIR",
              type=click.Path(file_okay=False, path_type=Path),
              help="Coarse-grain the frames in the --from/--to window (their average) into "
                   "density, velocity, temperature and stress fields: <stem>_fields.h5 and PNG "
                   "maps into DIR; a silo also gets its outlet profiles and their fits.")
@click.option("--cg-width", "cg_width", metavar="W", type=float, default=None,
              help="--fields: width (standard deviation) of the Gaussian coarse-graining "
                   "function, in σ (default: the mean grain diameter; cut at 3W).")
@click.option("--grid", "grid", metavar="H", type=float, default=None,
              help="--fields: grid spacing in σ (default W/2; not finer than a tenth of the "
                   "mean grain diameter).")
@click.option("--fields-every", "fields_every", metavar="K", type=int, default=1,
              help="--fields: average every K-th frame of the window (default 1).")
@click.option("--contacts", "contacts", is_flag=True,
              help="Analyse the stored contact tables (output.contacts_every) in the --from/--to "
                   "window: coordination with and without rattlers, P(f/<f>) and its "
                   "exponential tail, fabric anisotropy, force chains, sliding contacts, "
                   "dissipated power by contact kind; with --plots DIR, the force network.")
@click.option("--dynamics", is_flag=True,
              help="The grains' dynamics from the frames in the --from/--to window: MSD(t), "
                   "the non-Gaussian parameter α₂(t), the diffusion coefficient, the VACF, the "
                   "Sonine coefficients a₂, a₃ and the temperatures, per species of a mixture.")
@click.option("--dynamics-every", "dynamics_every", metavar="K", type=int, default=None,
              help="--dynamics: read every K-th frame of the window (default: at most 4000 "
                   "frames).")
@click.option("--msd-fit", "msd_fit", metavar="T1:T2", default=None,
              help="--dynamics: fit the diffusion coefficient over the lag times T1 … T2 (τ; "
                   "default: a tenth to a half of the window).")
@click.option("--chute", is_flag=True,
              help="A chute (rough base, gravity.angle): the steady window, u_x(y) and φ(y) "
                   "across the depth, Bagnold's fit and the budget with the crossings of x = "
                   "L_x booked (docs/geometry_chute.md; --cg-width sets the profiles' width).")
@click.option("--vibrated-bed", "vibrated_bed", is_flag=True,
              help="A vibrated bed (a floor wall with oscillate under gravity): the centre-of-"
                   "mass height over whole periods, against Γ = Aω²/g across the FILEs "
                   "(docs/geometry_vibrated.md).")
def analyze(files, as_json, csv_dir, plots_dir, t_from, t_to, clogging, clog_time, fields_dir,
            cg_width, grid, fields_every, contacts, dynamics, dynamics_every, msd_fit, chute,
            vibrated_bed):
    """Fit velocity Gaussians, cooling (Haff's law) and silo flow rates of granmd output FILEs.

    Several silo FILEs with different apertures also get the Beverloo fits
    W = C(D−k)^(3/2) and W = C(D−k)^β. Silo FILEs get clogging statistics from their exits:
    clogs (no exit for --clog-time), avalanche sizes, the mean ⟨s⟩ and an exponential-tail fit.
    Sheared FILEs ([shear]) get their rheology: μ = τ/P, the inertial number I, the area fraction,
    the coordination number and the velocity profile in the steady window; several of them also
    the fits μ(I) (Jop et al. 2006) and φ(I) (da Cruz et al. 2005). With --fields DIR, also the
    coarse-grained fields of each FILE (Goldhirsch 2010; Weinhart et al. 2012). With --dynamics,
    the MSD, α₂, D, the VACF and the Sonine coefficients.
    """
    from granmd.analysis.batch import analyse_files

    if not dynamics:
        given = [name for name, value in (("--dynamics-every", dynamics_every),
                                          ("--msd-fit", msd_fit)) if value is not None]
        if given:
            raise click.UsageError(f"{given[0]} needs --dynamics")
    fit = _fit_window(msd_fit) if msd_fit is not None else None
    if dynamics:
        from granmd.analysis.dynamics import GrainDynamics

        GrainDynamics(t_from, t_to, dynamics_every, fit)  # bad settings: now

    if fields_dir is None:
        given = [name for name, value in (("--cg-width", None if chute else cg_width),
                                          ("--grid", grid),
                                          ("--fields-every", fields_every != 1 or None))
                 if value is not None]
        if given:
            raise click.UsageError(f"{given[0]} needs --fields DIR")
    else:
        from granmd.analysis.fields import CoarseGrainedFields

        CoarseGrainedFields(cg_width, grid, t_from, t_to, fields_every)  # bad settings: now
    if contacts:
        from granmd.analysis.contact_network import check_contact_files

        check_contact_files(files)  # a file without tables: refused before anything is done
    batch = analyse_files(files, t_from, t_to, clog_time, clogging)
    if contacts:
        from granmd.analysis.batch import contact_files

        contact_files(batch, files)
    if fields_dir is not None:
        from granmd.analysis.batch import coarse_grain_files

        coarse_grain_files(batch, files, cg_width, grid, fields_every)
    if dynamics:
        from granmd.analysis.batch import dynamics_of_files

        dynamics_of_files(batch, files, dynamics_every, fit)
    if chute:
        from granmd.analysis.chute import chute_files

        chute_files(batch, files, cg_width)
    if vibrated_bed:
        from granmd.analysis.vibrated_bed import vibrated_bed_files

        vibrated_bed_files(batch, files)
    if as_json:
        click.echo(json.dumps(batch.document(), indent=2, ensure_ascii=False))
    else:
        click.echo(batch.text())
    for path in batch.write(csv_dir, plots_dir, fields_dir):
        click.echo(f"wrote {path}", err=True)


def _fit_window(text: str) -> tuple[float, float]:
    """``T1:T2`` as two numbers; a UsageError names what is wrong."""
    try:
        t1, t2 = (float(part) for part in text.split(":"))
    except ValueError:
        raise click.UsageError(f"--msd-fit {text!r}: expected T1:T2, two lag times in τ "
                               f"(e.g. 2:10)") from None
    return t1, t2
