"""The ``granmd`` command line: one click command per sub-command, each a thin layer over a module."""

from __future__ import annotations

import errno
import os
import re
import sys
from pathlib import Path

import click

from granmd import __version__
from granmd.errors import GranmdError, InputFileError, OutputError

#: errno values that only a write can meet: the data had nowhere to go.
WRITE_ERRNOS = {errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.EFBIG}
#: Longest line granmd prints for one error; a longer message (a huge value quoted back) is cut.
MAX_LINE = 2000
#: Parameters of the sub-commands that name what they write whole (analysis tables and figures,
#: exports, films): when a write fails, the files the command added there are removed, since a
#: partial result is no result. A run's output is not among them: its checkpoints make a file
#: cut short resumable, so it stays for ``--resume``.
RESULT_PARAMS = ("out", "csv_dir", "plots_dir", "fields_dir")
#: Parameters naming what a sub-command writes, named when the system's error names no file.
TARGET_PARAMS = RESULT_PARAMS + ("output", "out_dir", "log_file")
_RESULTS = "granmd.results"


def one_line(text: str) -> str:
    """``text`` with every run of whitespace (newlines included) folded into one space."""
    line = " ".join(str(text).split())
    return line if len(line) <= MAX_LINE else line[:MAX_LINE - 1] + "…"


def _hdf5_field(message: str, name: str) -> str | None:
    match = re.search(rf"\b{name} = '([^']*)'", message)
    return match.group(1) if match else None


def _within(path, target) -> bool:
    p, t = Path(os.path.abspath(path)), Path(os.path.abspath(target))
    return p == t or t in p.parents


def os_error(err: OSError, targets=()) -> GranmdError:
    """An OS or HDF5 error that reached the command line, as the error to report.

    The file is the one the error names (HDF5 puts it into its message), else the command's
    ``targets``; the cause is the system's. No space, quota, a read-only file system or a file
    too large is an :class:`OutputError` (exit 4); so is any failure on a path that does not
    exist yet (it was being created). Anything else is a file that could not be read: an
    :class:`InputFileError`.
    """
    message = err.strerror or str(err)
    path = err.filename or _hdf5_field(message, "name") or _hdf5_field(message, "filename")
    if err.filename is not None:  # the operating system's own error
        reason = message
    else:  # HDF5's: "what failed (details, …, error message = '…', …)"
        reason = _hdf5_field(message, "error message") or message
    code = err.errno
    if code is None:
        match = re.search(r"\berrno = (\d+)", message)
        code = int(match.group(1)) if match else None
    writing = (code in WRITE_ERRNOS or re.search(r"\b(write|create|flush)", message, re.I)
               or (path is not None and not os.path.lexists(path)))
    where = f"{path}: " if path else "an input file: "
    named = ", ".join(map(str, targets))
    if writing and not path:
        where = f"{named}: " if targets else "the results: "
    elif writing and targets and not any(_within(path, t) for t in targets):
        where = f"{path} (written first, then renamed to {named}): "
    if writing:
        return OutputError(f"cannot write {where}{reason}")
    return InputFileError(f"cannot read {where}{reason}")


def _key_hint(err: click.UsageError) -> str:
    """For an unknown option named as a scene key (``--steps``, ``--aperture``) of a command
    that takes ``--set``: the line saying how to set that key (else "")."""
    if not isinstance(err, click.NoSuchOption) or err.ctx is None:
        return ""
    if not any("--set" in p.opts for p in err.ctx.command.params):
        return ""
    from granmd.config import all_keys

    name = err.option_name.lstrip("-").replace("-", "_")
    keys = [k for k in all_keys() if k.split(".", 1)[1] == name]
    if not keys:
        return ""
    return (f"no such option {err.option_name!r}; a scene key is set with "
            + " or ".join(f"--set {k}=…" for k in keys))


class _Results:
    """What the result paths of one command (RESULT_PARAMS) held before it ran, so that the
    files a failed write left there can be removed; files that were there before stay."""

    def __init__(self, params: dict):
        self.targets = [v for k in TARGET_PARAMS if (v := params.get(k))]
        paths = [Path(v) for k in RESULT_PARAMS if (v := params.get(k))]
        self.before = {p: (set(os.listdir(p)) if p.is_dir() else os.path.lexists(p))
                       for p in paths}

    def remove_added(self) -> None:
        for p, before in self.before.items():
            try:
                if before is False and p.is_file() and not p.is_symlink():
                    p.unlink()
                elif before is not True and p.is_dir() and not p.is_symlink():
                    for name in set(os.listdir(p)) - (before or set()):
                        if (p / name).is_file() and not (p / name).is_symlink():
                            (p / name).unlink()
                    if before is False and not os.listdir(p):
                        p.rmdir()
            except OSError:  # what cannot be removed is named by the error line already
                pass


class _Group(click.Group):
    """A group that ends every refusal with one line on stderr and its exit code: a
    :class:`GranmdError`, a click usage error (bad option, missing or wrong path), an OS or
    HDF5 error (:func:`os_error`) and an allocation beyond the machine's memory."""

    @staticmethod
    def _remove_partial(ctx) -> None:
        results = ctx.meta.get(_RESULTS)
        if results is not None:
            results.remove_added()

    @staticmethod
    def _refuse(line: str, code: int):
        click.echo(f"granmd: error: {one_line(line)}", err=True)
        sys.exit(code)

    @classmethod
    def _usage(cls, err: click.UsageError):
        where = err.ctx.command_path if err.ctx is not None else "granmd"
        cls._refuse(f"{_key_hint(err) or err.format_message()} (see '{where} --help')",
                    err.exit_code)

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click.UsageError as err:  # the group's own options
            self._usage(err)

    def resolve_command(self, ctx, args):
        """The sub-command, and (for :class:`_Results`) what its result paths hold now: its
        arguments parsed once more, without callbacks or prompts."""
        name, cmd, rest = super().resolve_command(ctx, args)
        if cmd is not None and not ctx.resilient_parsing:
            try:
                with cmd.make_context(name, list(rest), parent=ctx,
                                      resilient_parsing=True) as probe:
                    ctx.meta[_RESULTS] = _Results(probe.params)
            except (click.ClickException, click.exceptions.Exit, OSError):
                pass  # the real parse reports it
        return name, cmd, rest

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except OutputError as err:
            self._remove_partial(ctx)
            self._refuse(str(err), err.exit_code)
        except GranmdError as err:
            self._refuse(str(err), err.exit_code)
        except click.UsageError as err:
            self._usage(err)
        except OSError as err:
            if err.errno == errno.EPIPE:  # stdout closed by the reader (``| head``): click's way
                raise
            results = ctx.meta.get(_RESULTS)
            bad = os_error(err, results.targets if results else ())
            if isinstance(bad, OutputError):
                self._remove_partial(ctx)
            self._refuse(str(bad), bad.exit_code)
        except MemoryError as err:
            detail = f" ({err})" if str(err) else ""
            self._refuse(f"not enough memory for this command{detail}; lower system.n_particles "
                         f"or free memory", GranmdError.exit_code)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="granmd")
def main():
    """granmd: batch simulation of 2D granular matter (soft disks, damping, kicks, silo)."""


# Sub-commands live beside the code they drive and register themselves here.
def _register():
    from granmd.cli.commands import register_all

    register_all(main)


_register()
