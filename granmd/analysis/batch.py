"""Several output files analysed together, as ``granmd analyze FILE...`` reports them: each
file's analysis (:func:`granmd.analysis.report.analyse_file`) and, for silo files with different
apertures, the Beverloo fits across them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from granmd.errors import InputFileError


def beverloo_over(analyses):
    """The Beverloo fits of the flow rates of several silo files (one aperture each; for grains of
    several sizes in number-mean diameters ⟨d⟩)."""
    from granmd.analysis.beverloo import BeverlooFit

    not_silo = [a.path for a in analyses if a.flow is None]
    if not_silo:
        raise InputFileError(f"{not_silo[0]}: no flow rate (not a silo scene, or no discharge), "
                             f"so it cannot join a flow rate against aperture table")
    return BeverlooFit().compute([a.result["silo"]["aperture"] for a in analyses],
                                 [a.flow.flow_rate for a in analyses],
                                 [a.flow.flow_rate_err for a in analyses])


def rheology_over(analyses):
    """The μ(I) and φ(I) fits across several sheared files (granmd.analysis.mu_of_i), and
    their JSON form."""
    from granmd.analysis.mu_of_i import RheologyFit
    from granmd.analysis.report import finite_or_none

    not_sheared = [a.path for a in analyses if a.shear is None]
    if not_sheared:
        raise InputFileError(f"{not_sheared[0]}: not a sheared run (shear.enabled is false), "
                             f"so it cannot join a μ(I) table")
    s = [a.shear for a in analyses]
    fit = RheologyFit().compute([x.inertial for x in s], [x.averages["mu"].mean for x in s],
                                [x.averages["mu"].err for x in s],
                                [x.averages["area_fraction"].mean for x in s],
                                [x.averages["area_fraction"].err for x in s],
                                [x.inertial_err for x in s])
    return fit, finite_or_none(fit.as_dict())


#: R² of the flow-rate line below which a silo's discharge was not steady: a steady discharge
#: fits its line with R² ≥ 0.997 (the Beverloo sweep of the manual); a flow that stopped and
#: started again (clogs) fits it far worse.
STEADY_R2 = 0.9


def unsteady_notes(analyses) -> list[str]:
    """A note for each silo file whose flow rate is not that of a steady discharge (a poor line,
    or clogs): it enters the Beverloo fits all the same, and the reader should know."""
    notes = []
    for a in analyses:
        if a.flow is None:
            continue
        clogs = a.clogging.n_clogs if a.clogging is not None else 0
        if not a.flow.r2 >= STEADY_R2 or clogs:  # nan: no discharge at all
            why = f"{clogs} clog(s), " if clogs else ""
            notes.append(f"{a.path}: not a steady discharge ({why}flow-rate line R² "
                         f"{a.flow.r2:.2g}); its W = {a.flow.flow_rate:.4g} enters the fits as "
                         f"it is (leave the file out, or fit a window with --from/--to)")
    return notes


@dataclass
class Batch:
    """The analyses of the files, the Beverloo fit across them (or None) and its JSON form."""

    analyses: list
    fit: object = None  # granmd.analysis.beverloo.BeverlooFit
    beverloo: dict | None = None
    t_from: float | None = None
    t_to: float | None = None
    fields: list | None = None  # granmd.analysis.fields.CoarseGrainedFields, one per file
    networks: list | None = None  # granmd.analysis.contact_network.ContactNetwork, one per file
    dynamics: list | None = None  # granmd.analysis.dynamics.GrainDynamics, one per file
    rheology_fit: object = None  # granmd.analysis.mu_of_i.RheologyFit
    rheology: dict | None = None
    blocks: list = field(default_factory=list)  # a scene's own lines of text (chute, bed)
    plotters: list = field(default_factory=list)  # f(dir) -> the PNG files a scene's plots wrote
    hopper: object = None  # granmd.analysis.hopper.HopperStudy, for several [hopper] files

    def document(self) -> dict:
        """What ``--json`` prints (stable keys)."""
        if len(self.analyses) == 1:
            return {**self.analyses[0].result, "beverloo": self.beverloo}
        hopper = {"hopper": self.hopper.as_dict()} if self.hopper is not None else {}
        return {"files": [a.result for a in self.analyses], "beverloo": self.beverloo,
                "rheology": self.rheology, **hopper}

    def text(self) -> str:
        """The tables printed without ``--json``."""
        from granmd.analysis.table import beverloo_block, file_block

        from granmd.analysis.contact_network import contacts_block

        blocks = [file_block(a.result) + contacts_block(a.result.get("contacts"))
                  for a in self.analyses]
        if self.beverloo is not None:
            blocks.append(beverloo_block(self.beverloo))
        if self.rheology is not None:
            from granmd.analysis.table import rheology_block

            blocks.append(rheology_block(self.rheology))
        if self.hopper is not None:
            blocks.append(self.hopper.text())
        return "\n\n".join(blocks + self.blocks)

    def write(self, csv_dir: Path | None = None, plots_dir: Path | None = None,
              fields_dir: Path | None = None) -> list:
        """CSV tables into ``csv_dir``, PNG figures into ``plots_dir`` and the coarse-grained
        fields (``<stem>_fields.h5`` and their maps) into ``fields_dir``; the files written."""
        written = []
        if fields_dir is not None and self.fields:
            from granmd.analysis.field_maps import write_maps

            fields_dir.mkdir(parents=True, exist_ok=True)
            for cgf in self.fields:
                stem = Path(cgf.path).stem
                written.append(cgf.write(fields_dir / f"{stem}_fields.h5"))
                written += write_maps(cgf, fields_dir, stem)
        if csv_dir is not None:
            from granmd.analysis.csv_tables import write_csv

            written += write_csv(csv_dir, self.analyses, self.beverloo, self.t_from, self.t_to,
                                 self.rheology)
        if plots_dir is not None:
            from granmd.analysis.plots import write_plots

            written += write_plots(plots_dir, self.analyses, self.fit, self.t_from, self.t_to,
                                   self.rheology_fit)
            if self.hopper is not None:
                written += self.hopper.write_plots(plots_dir)
            if self.networks:
                from granmd.analysis.network_plot import write_network_plots

                for cn, box, aperture in self.networks:
                    written += write_network_plots(cn, box, plots_dir, Path(cn.path).stem,
                                                   aperture)
            plots_dir.mkdir(parents=True, exist_ok=True)
            for plot in self.plotters:
                written += plot(plots_dir)
            if self.dynamics:
                from granmd.analysis.dynamics_plots import write_dynamics_plot

                written += [write_dynamics_plot(d, plots_dir, Path(a.path).stem)
                            for d, a in zip(self.dynamics, self.analyses)]
        return written


def analyse_files(files, t_from: float | None = None, t_to: float | None = None,
                  clog_time: float | None = None, clogging: bool = False) -> Batch:
    """Analyse every file between ``t_from`` and ``t_to``; fit Beverloo's law when there are
    several files and any is a silo. ``clog_time`` and ``clogging``: the clogging statistics
    (:func:`granmd.analysis.report.analyse_file`); a ``clog_time`` asks for them too."""
    from granmd.analysis.clogging import check_clog_time
    from granmd.analysis.report import analyse_file, finite_or_none

    if t_from is not None and t_to is not None and t_to <= t_from:
        raise InputFileError(f"--to {t_to:g} must be later than --from {t_from:g}")
    if clog_time is not None:
        check_clog_time(clog_time)
        clogging = True
    analyses = [analyse_file(path, t_from, t_to, clog_time, clogging) for path in files]
    fit = study = None
    if len(analyses) > 1:  # [hopper] files: a fit per half-angle instead of one across all
        from granmd.analysis.hopper import HopperStudy, hopper_files

        hoppers = hopper_files(files, analyses)
        study = HopperStudy(hoppers).compute() if hoppers else None
    if len(analyses) > 1 and study is None and any(a.result["silo"] is not None
                                                   for a in analyses):
        fit = beverloo_over(analyses)
    beverloo = finite_or_none(fit.as_dict()) if fit is not None else None
    if beverloo is not None:
        from granmd.analysis.beverloo import unit_notes

        notes = unit_notes([a.polydisperse for a in analyses],
                           [a.aperture_unit for a in analyses]) + unsteady_notes(analyses)
        if notes:
            beverloo["notes"] = notes
    batch = Batch(analyses, fit, beverloo, t_from, t_to, hopper=study)
    sheared = [a for a in analyses if a.shear is not None]
    if len(analyses) > 1 and sheared:
        batch.rheology_fit, batch.rheology = rheology_over(analyses)
    return batch


def coarse_grain_files(batch: Batch, files, width=None, spacing=None, every: int = 1) -> Batch:
    """The coarse-grained fields of every file (``granmd analyze --fields``) over the batch's
    window, their summaries as each file's ``fields`` key (and their notes in its notes). All are
    computed before anything is written, so bad settings leave nothing behind."""
    from granmd.analysis.fields import CoarseGrainedFields
    from granmd.analysis.report import finite_or_none
    from granmd.io.reader import RunFile

    stems = [Path(f).stem for f in files]
    twice = sorted({s for s in stems if stems.count(s) > 1})
    if twice:
        raise InputFileError(f"--fields: several files are named {twice[0]}.h5; their fields "
                             f"would share {twice[0]}_fields.h5")
    batch.fields = []
    for path, analysis in zip(files, batch.analyses):
        cgf = CoarseGrainedFields(width, spacing, batch.t_from, batch.t_to, every)
        with RunFile(path) as run:
            cgf.compute(run)
        summary = cgf.summary()
        flow = analysis.result.get("silo") or {}
        if summary.get("aperture") is not None and flow.get("flow_rate") is not None:
            summary["aperture"]["flow_rate"] = flow["flow_rate"]
        analysis.result["fields"] = finite_or_none(summary)
        analysis.result["notes"] = analysis.result["notes"] + cgf.notes
        batch.fields.append(cgf)
    return batch


def contact_files(batch: Batch, files) -> Batch:
    """The contact network of every file (``granmd analyze --contacts``) over the batch's window,
    its summary as each file's ``contacts`` key."""
    from granmd.analysis.contact_network import ContactNetwork
    from granmd.analysis.report import finite_or_none
    from granmd.io.reader import RunFile

    batch.networks = []
    for path, analysis in zip(files, batch.analyses):
        with RunFile(path) as run:
            cn = ContactNetwork(batch.t_from, batch.t_to).compute(run)
            box = run.box
            aperture = run.aperture * run.aperture_unit if run.is_silo else None
        analysis.result["contacts"] = finite_or_none(cn.summary())
        batch.networks.append((cn, box, aperture))


def dynamics_of_files(batch: Batch, files, every: int | None = None, fit=None) -> Batch:
    """The grains' dynamics of every file (``granmd analyze --dynamics``) over the batch's
    window: each file's ``dynamics`` key (and its notes in the file's notes)."""
    from granmd.analysis.dynamics import GrainDynamics
    from granmd.analysis.report import finite_or_none
    from granmd.io.reader import RunFile

    batch.dynamics = []
    for path, analysis in zip(files, batch.analyses):
        dyn = GrainDynamics(batch.t_from, batch.t_to, every, fit)
        with RunFile(path) as run:
            dyn.compute(run)
        analysis.result["dynamics"] = finite_or_none(dyn.as_dict())
        analysis.result["notes"] = analysis.result["notes"] + dyn.notes
        batch.dynamics.append(dyn)
    return batch
