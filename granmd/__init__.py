"""granmd: a batch simulator of two-dimensional granular matter.

The public Python API, for notebooks and scripts (the command line is a thin layer over it)::

    import granmd
    import numpy as np

    scene = granmd.load_scene("configs/silo.toml", {"silo.aperture": 4.0, "run.steps": 5000})
    result = granmd.run_to_file(scene, "silo4.h5", force=True)  # `granmd run --force`: re-run
    print(result.status, result.summary["final_temperature"])   # a cell and it overwrites

    sim = granmd.Simulation(scene)                    # or step it in memory
    sim.start()
    sim.run_until(1000)                               # to step 1000, the buffers drained
    x, v = sim.positions(), sim.velocities()          # grains in their original order
    saved = {k: np.array(a) for k, a in sim.state().items()}  # a checkpoint (state(): views)
    sim.advance(2000)                                 # to step 2000 or a full buffer, whose
    rows = sim.take_observables()                     # rows: columns sim.observable_columns
    sim.drain()                                       # the frames and events too
    sim.restore(saved)                                # back to step 1000, bit for bit

The flow of a run, one package a stage: ``config`` (TOML scene → validated model) → ``scene``
(numbers the kernel needs, initial state) → ``engine`` (the enabled ``effects`` assembled into one
jitted step kernel) → ``simulation`` → ``run`` (the run loop) → ``io`` (H5MD file) →
``analysis``.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["Simulation", "Status", "load_scene", "run_to_file", "__version__"]


def load_scene(source=None, overrides=None):
    """A validated scene from a TOML file path, a dict of sections (``{"silo": {"enabled":
    True}}``) or None (the defaults), with ``overrides``: a dict ``{"section.key": value}`` or a
    list of ``"section.key=value"`` strings, as ``granmd run --set``. Bad input raises
    :class:`granmd.errors.ConfigError` with the one-line message the command line prints."""
    import copy

    from granmd import config

    if isinstance(overrides, dict):
        items = []
        for key, value in overrides.items():
            section, _, name = key.partition(".")
            items.append((section, name, value))
    else:
        items = None
    if isinstance(source, dict):
        data, where = copy.deepcopy(source), "scene dict"
    elif source is None:
        data, where = {}, "defaults"
    else:
        data, where = config.read_toml(source, "scene file", config.ConfigError), str(source)
    if items is None:
        config.apply_overrides(data, list(overrides or ()))
    else:
        for section, name, value in items:
            if not name or not isinstance(data.setdefault(section, {}), dict):
                raise config.ConfigError(f"override {section}.{name}: expected section.key")
            data[section][name] = value
    return config.validate(data, where)


def run_to_file(scene, output=None, *, force: bool = False, resume: bool = False,
                quiet: bool = True):
    """Run ``scene`` to its H5MD file (``output`` overrides ``output.path``) with the runner of
    ``granmd run``: lock, checkpoints, resume, summary (``granmd.run`` is the run-loop
    package, hence the longer name). An existing file is refused (a
    :class:`granmd.errors.GranmdError`) unless ``force`` (``--force``: overwrite it) or
    ``resume`` (``--resume``: continue it). Returns the
    :class:`granmd.run.runner.RunResult` (status, summary, exit code, message)."""
    from granmd import config
    from granmd.run.runner import Run

    if output is not None:
        data = scene.model_dump()
        data["output"]["path"] = str(output)
        scene = config.validate(data, "granmd.run")
    return Run(scene, force=force, resume=resume, quiet=quiet).execute()


def __getattr__(name):
    if name == "Simulation":
        from granmd.simulation import Simulation

        return Simulation
    if name == "Status":
        from granmd.engine.status import Status

        return Status
    raise AttributeError(f"module 'granmd' has no attribute {name!r}")
