"""Whether a checkpoint slot can be resumed: every array checked before anything is restored.

A slot is checked against the :class:`~granmd.simulation.Simulation` that will take it (each
array's dtype and shape, finite state, the neighbour list's indices within the grains, the
memory permutation, the counters of the buffers) and against the output file it belongs to
(every series it counts holds that many rows, the rows it counts end where the step says and
no row it does not count is earlier). A value the kernel would index with is never trusted:
a damaged slot is named and the other one tried (:func:`granmd.run.resume.choose`).
"""

from __future__ import annotations

import h5py
import numpy as np

from granmd.io import layout


class Damaged(ValueError):
    """Why a slot (or the file) cannot be resumed, in words that finish a sentence."""


def missing_paths(f: h5py.File, sim) -> list[str]:
    """The objects a resumed run writes to that ``f`` lacks (or holds as another kind)."""
    groups = [layout.SUMMARY, layout.NEIGHBORS, layout.COUNTERS, layout.PARAMETERS]
    datasets = [layout.SCENE_TOML]
    for name in layout.HISTOGRAM_NAMES:
        datasets.append(f"{layout.HISTOGRAMS}/{name}/counts")
    for path in _frame_series(sim) + [layout.observable(n) for n in sim.observable_names()]:
        datasets += [f"{path}/step", f"{path}/time", f"{path}/value"]
    for log in sim.event_logs():
        datasets += [f"{layout.event_log(log.name)}/{c}" for c in ("step", "particle", log.value)]
    out = [p for p in groups if not isinstance(f.get(p), h5py.Group)]
    return out + [p for p in datasets if not isinstance(f.get(p), h5py.Dataset)]


def _frame_series(sim) -> list[str]:
    return [layout.POSITION, layout.VELOCITY] + (
        [layout.ANGLE, layout.ANGULAR_VELOCITY] if sim.rotating else [])


def check_slot(ck, sim, f: h5py.File) -> None:
    """Raise :class:`Damaged` unless checkpoint ``ck`` (read from ``f``) can be restored into
    ``sim`` (constructed, not started) and continues ``f``."""
    _check_arrays(ck.state, sim)
    _check_series(ck, sim, f)


def _scalar(state: dict, key: str, kind: str):
    value = np.asarray(state[key])
    if value.shape != () or value.dtype.kind not in kind:
        raise Damaged(f"{key} is {value.dtype}{list(value.shape)}, not a single number")
    return value[()]


def _check_arrays(state: dict, sim) -> None:
    ref = sim.state()  # the arrays a fresh simulation of this scene has: their dtypes, shapes
    lacking = [k for k in ref if k not in state]
    if lacking:
        raise Damaged(f"it lacks {', '.join(lacking)}")
    n = sim.n
    for key, want in ref.items():
        if key in ("xi", "nbr_flat", "step", "nbr_capacity", "initial_temperature"):
            continue
        have = np.asarray(state[key])
        if have.shape != want.shape or have.dtype != want.dtype:
            raise Damaged(f"{key} is {have.dtype}{list(have.shape)}, this scene needs "
                          f"{want.dtype}{list(want.shape)}")
        if have.dtype.kind == "f" and key != "prm" and not np.isfinite(have).all():
            raise Damaged(f"{key} holds non-finite values")
    prm = np.asarray(state["prm"])
    if (~np.isfinite(prm) & (prm != ref["prm"])).any():
        raise Damaged("prm holds non-finite values")
    if not np.isfinite(_scalar(state, "initial_temperature", "f")):
        raise Damaged("initial_temperature is not finite")
    if not np.array_equal(np.sort(state["ids"]), np.arange(n)):
        raise Damaged("ids is not a permutation of the grains")
    for key in ("size", "mass"):
        if key in ref and not (np.asarray(state[key]) > 0).all():
            raise Damaged(f"{key} holds values that are not positive")
    if (np.asarray(state["hist"]) < 0).any():
        raise Damaged("hist holds negative counts")
    _check_counters(state, sim)
    _check_neighbours(state, sim)


def _check_counters(state: dict, sim) -> None:
    table = sim.kernel.slots.counter
    icnt = np.asarray(state["icnt"])
    if int(icnt[table["step"]]) != int(state["step"]):
        raise Damaged(f"its step counter {int(icnt[table['step']])} differs from step "
                      f"{int(state['step'])}")
    for name in sim.PENDING:
        if int(icnt[table[name]]) != 0:
            raise Damaged(f"its counter {name} is {int(icnt[table[name]])}, not 0")


def _check_neighbours(state: dict, sim) -> None:
    """The rows ``nbr_flat`` (row after row, ``nnb[i]`` each) list, for grain i, grains j with
    i < j < N (the kernel indexes the grains with them); the capacity is no more than a list
    build allocates."""
    n = sim.n
    cap = int(_scalar(state, "nbr_capacity", "iu"))
    most = max(sim.lists.nbr.shape[1], n + n // 4 + 4)  # neighbors: most + most // 4 + 4
    if not 1 <= cap <= most:
        raise Damaged(f"nbr_capacity = {cap} is outside 1 … {most}")
    nnb = np.asarray(state["nnb"])
    if n and ((nnb < 0).any() or int(nnb.max()) > cap):
        raise Damaged(f"nnb holds row lengths outside 0 … nbr_capacity = {cap}")
    flat = np.asarray(state["nbr_flat"])
    if flat.ndim != 1 or flat.dtype != np.int32 or len(flat) != int(nnb.sum()):
        raise Damaged(f"nbr_flat is {flat.dtype}{list(flat.shape)}, the rows (nnb) count "
                      f"{int(nnb.sum())} int32 entries")
    row = np.repeat(np.arange(n), nnb)
    if ((flat <= row) | (flat >= n)).any():
        raise Damaged(f"nbr_flat holds grain indices outside i < j < {n}")
    if sim.rotating:
        xi = np.asarray(state.get("xi", np.zeros(0)))
        if xi.ndim == 1:  # (written before contacts kept several floats)
            xi = xi[:, None]
        need = (len(flat), sim.kernel.history_width)
        if xi.shape != need or xi.dtype.kind != "f" or not np.isfinite(xi).all():
            raise Damaged(f"xi is {xi.dtype}{list(xi.shape)}, the list needs finite histories "
                          f"{list(need)} (pairs, floats each)")


def _check_series(ck, sim, f: h5py.File) -> None:
    """Each series holds the rows ``ck.sizes`` counts; the counted rows end at the last row
    recorded at or before ``ck.step`` (one every ``every`` steps at least) and every later row
    of the file (cut away on resume) is after it."""
    logs = sim.event_logs()
    if len(ck.sizes["events"]) != len(logs):
        raise Damaged(f"sizes counts {len(ck.sizes['events'])} event logs, the scene has "
                      f"{len(logs)}")
    o = sim.scene.output
    series = [(p, ck.sizes["frames"], o.steps_per_display, ("step", "time", "value"))
              for p in _frame_series(sim)]
    series += [(layout.observable(name), ck.sizes["observables"], o.observables_every,
                ("step", "time", "value")) for name in sim.observable_names()]
    series += [(layout.event_log(log.name), rows, None, ("step", "particle", log.value))
               for log, rows in zip(logs, ck.sizes["events"])]
    for path, rows, every, columns in series:
        lengths = {c: f[path][c].shape[0] for c in columns}
        short = {c: k for c, k in lengths.items() if k < rows}
        if short:
            raise Damaged(f"sizes counts {rows} rows of {path}, which holds "
                          f"{', '.join(f'{c} {k}' for c, k in short.items())}")
        # the last counted row and the first uncounted one (when there are such rows)
        ends = [int(s) for s in f[path]["step"][max(rows - 1, 0):rows + 1]]
        last = ends[0] if rows else None
        after = ends[-1] if len(ends) > (1 if rows else 0) else None
        if every is not None and (last is None or not last <= ck.step < last + every):
            raise Damaged(f"sizes counts {rows} rows of {path}, whose last (step {last}) is not "
                          f"the last one recorded by step {ck.step}")
        if last is not None and last > ck.step:
            raise Damaged(f"{path} counts a row of step {last}, after step {ck.step}")
        if after is not None and after <= ck.step:
            raise Damaged(f"{path} holds an uncounted row of step {after}, not after "
                          f"step {ck.step}")
