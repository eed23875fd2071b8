"""The hard-case suite of issue 6 (a package, so its conftest and helpers do not shadow tests/conftest.py)."""
