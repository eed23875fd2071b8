"""The run loop and what surrounds it: lock, signals, appender, progress, resume."""
