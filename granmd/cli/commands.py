"""Registry of sub-commands: each module that provides one is listed here, in help order."""


def register_all(group):
    from granmd.cli import run as run_command

    group.add_command(run_command.run)
    group.add_command(run_command.config)

    from granmd.analysis import render
    from granmd.analysis.command import analyze
    from granmd.io import export
    from granmd.studies.accuracy import accuracy
    from granmd.studies.sweep import sweep

    group.add_command(analyze)
    group.add_command(export.export)
    group.add_command(render.render)
    group.add_command(accuracy)
    group.add_command(sweep)
    from granmd.cli.compile import compile_command; group.add_command(compile_command)
