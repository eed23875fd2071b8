"""granmd: a batch simulator of two-dimensional granular matter.

The flow of a run, one module a stage: ``config`` (TOML scene → validated model) →
``scene`` (numbers the kernel needs, initial state) → ``engine`` (the enabled ``effects``
assembled into one jitted step kernel, with ``neighbors``) → ``writer`` (H5MD file, paths in
``layout``) → ``analysis``.
"""

__version__ = "0.1.0"
