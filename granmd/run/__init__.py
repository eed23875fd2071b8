"""The run loop and what surrounds it, one concern a module: ``runner`` (:class:`Run`, the loop),
``resume``, ``lock``, ``signals``, ``appender``, ``output`` (the file side), ``schedule`` (wall
time), ``progress`` (what the user sees) and ``result`` (how a run ended).

Nothing is imported here, so ``granmd.run.schedule`` and ``granmd.run.progress`` stay cheap for
the command line."""
