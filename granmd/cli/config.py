"""``granmd config``: the default scene, or the table of its keys."""

from __future__ import annotations

import click

from granmd import config as _config


@click.command()
@click.option("--markdown", is_flag=True, help="Print the table of keys (as in the docs).")
def config(markdown):
    """Print the complete default scene, one comment per key (granmd config > my.toml)."""
    click.echo(_config.keys_markdown() if markdown else _config.default_scene_toml())
