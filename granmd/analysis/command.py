"""``granmd analyze FILE... [--json] [--csv DIR] [--plots DIR] [--from T] [--to T]``."""

from __future__ import annotations

import json
from pathlib import Path

import click

from granmd.errors import InputFileError


def beverloo_over(analyses):
    """The Beverloo fits of the flow rates of several silo files (one aperture each)."""
    from granmd.analysis.beverloo import BeverlooFit

    not_silo = [a.path for a in analyses if a.flow is None]
    if not_silo:
        raise InputFileError(f"{not_silo[0]}: no flow rate (not a silo scene, or no discharge), "
                             f"so it cannot join a flow rate against aperture table")
    return BeverlooFit().compute([a.result["silo"]["aperture"] for a in analyses],
                                 [a.flow.flow_rate for a in analyses],
                                 [a.flow.flow_rate_err for a in analyses])


@click.command("analyze")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON (stable keys).")
@click.option("--csv", "csv_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path),
              help="Write the time series and histograms as CSV files into DIR.")
@click.option("--plots", "plots_dir", metavar="DIR",
              type=click.Path(file_okay=False, path_type=Path),
              help="Write PNG figures into DIR.")
@click.option("--from", "t_from", metavar="T", type=float, default=None,
              help="Analyse from time T on (also the start of the flow-rate fit); velocity "
                   "histograms are then recomputed from the stored frames.")
@click.option("--to", "t_to", metavar="T", type=float, default=None, help="Analyse up to time T.")
def analyze(files, as_json, csv_dir, plots_dir, t_from, t_to):
    """Fit velocity Gaussians, cooling (Haff's law) and silo flow rates of granmd output FILEs.

    Several silo FILEs with different apertures also get the Beverloo fits
    W = C(D−k)^(3/2) and W = C(D−k)^β.
    """
    from granmd.analysis.report import analyse_file, finite_or_none

    if t_from is not None and t_to is not None and t_to <= t_from:
        raise InputFileError(f"--to {t_to:g} must be later than --from {t_from:g}")
    analyses = [analyse_file(path, t_from, t_to) for path in files]
    fit = None
    if len(analyses) > 1 and any(a.result["silo"] is not None for a in analyses):
        fit = beverloo_over(analyses)
    beverloo = finite_or_none(fit.as_dict()) if fit is not None else None

    if as_json:
        if len(analyses) == 1:
            document = {**analyses[0].result, "beverloo": beverloo}
        else:
            document = {"files": [a.result for a in analyses], "beverloo": beverloo}
        click.echo(json.dumps(document, indent=2, ensure_ascii=False))
    else:
        from granmd.analysis.table import beverloo_block, file_block

        blocks = [file_block(a.result) for a in analyses]
        if beverloo is not None:
            blocks.append(beverloo_block(beverloo))
        click.echo("\n\n".join(blocks))
    written = []
    if csv_dir is not None:
        from granmd.analysis.csv_tables import write_csv

        written += write_csv(csv_dir, analyses, beverloo, t_from, t_to)
    if plots_dir is not None:
        from granmd.analysis.plots import write_plots

        written += write_plots(plots_dir, analyses, fit, t_from, t_to)
    for path in written:
        click.echo(f"wrote {path}", err=True)
