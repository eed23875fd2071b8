"""Registry of sub-commands: each module that provides one is listed here, in help order."""


def register_all(group):
    from granmd import run_command

    group.add_command(run_command.run)
    group.add_command(run_command.config)

    from granmd import export, render
    from granmd.analysis.command import analyze

    group.add_command(analyze)
    group.add_command(export.export)
    group.add_command(render.render)
    from granmd.accuracy import accuracy; group.add_command(accuracy)
    from granmd.sweep import sweep; group.add_command(sweep)
