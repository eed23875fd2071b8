"""The ``granmd`` command line: one click command per sub-command, each a thin layer over a module."""

from __future__ import annotations

import sys

import click

from granmd import __version__
from granmd.errors import GranmdError


class _Group(click.Group):
    """A group that turns every :class:`GranmdError` into one line on stderr and its exit code."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except GranmdError as err:
            click.echo(f"granmd: error: {err}", err=True)
            sys.exit(err.exit_code)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="granmd")
def main():
    """granmd: batch simulation of 2D granular matter (soft disks, damping, kicks, silo)."""


# Sub-commands live beside the code they drive and register themselves here.
def _register():
    from granmd.cli.commands import register_all

    register_all(main)


_register()
