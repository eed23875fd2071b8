"""The errors granmd reports to a user as one line, with the exit code each one ends with."""


class GranmdError(Exception):
    """A problem with the user's input or files: one line on stderr, no traceback."""

    exit_code = 2


class ConfigError(GranmdError):
    """A scene file or ``--set`` override that does not validate."""


class InputFileError(GranmdError):
    """An input file (HDF5, initial state, sweep) that cannot be used."""


class RunFault(GranmdError):
    """A runtime guard stopped the run (non-finite state, particle outside the box, KE jump)."""

    exit_code = 3


class OutputError(GranmdError):
    """Writing a result failed in the operating system or HDF5 (no space, quota, read-only file
    system, I/O error): nothing was wrong with the input, and the same command can be run again
    once the target is writable. Exit code 4."""

    exit_code = 4
