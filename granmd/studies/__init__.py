"""Studies built on runs: the accuracy study and parameter sweeps."""
