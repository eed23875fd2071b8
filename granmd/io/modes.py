"""File modes: a result written to a temporary file beside its target and renamed into place
gets the mode a plainly created file would have, 0666 less the process's umask (``mkstemp``
makes 0600, GSD's library 0640)."""

from __future__ import annotations

import os


def umask() -> int:
    """The process's umask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def follow_umask(path) -> None:
    """Give ``path`` the mode 0666 & ~umask."""
    os.chmod(path, 0o666 & ~umask())
