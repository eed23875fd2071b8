"""The ``[initial]`` section: where the start comes from and how it is made."""

from __future__ import annotations

from typing import Literal

from pydantic import field_validator

from granmd.config.base import _Section, _key


class Initial(_Section):
    file: str = _key("", "start from the last frame of this H5MD file (empty: random start)")
    relax: bool = _key(False, "before the run, relax the initial positions by FIRE energy "
                              "minimisation of the pair potential alone (no damping, gravity or "
                              "kicks; silo walls kept) until no grain feels more than "
                              "initial.force_tolerance; the velocities stay as drawn or read; see "
                              "granmd/relax.py")
    protocol: Literal["insert", "jam", "compress"] = _key(
        "insert", "how a fresh start places the grains: insert (random insertion without "
                  "overlaps, or a jittered lattice), jam (uniformly random overlapping positions "
                  "minimised by FIRE with the scene's repulsive contact: a packing at any area "
                  "fraction up to 0.95, jammed above φ_J; O'Hern et al. 2003) or compress (an "
                  "isotropic compression with the scene's full contact law, friction included, "
                  "and a Stokes drag, from area fraction 0.4 at compression_rate, then held "
                  "until at rest); periodic boxes; see granmd/packing.py")
    force_tolerance: float = _key(1e-3, "initial.relax, jam and compress stop when no grain feels "
                                        "a net force above this", unit="ε/σ", gt=0.0, le=1.0)
    compression_rate: float = _key(1e-3, "compress: the growth dφ/dt of the area fraction",
                                   unit="1/τ", gt=0.0, le=1.0)
    compression_drag: float = _key(1.0, "compress: the Stokes drag coefficient b (F = −b·v) on "
                                        "every grain while it compresses and comes to rest",
                                   unit="(mε)^(1/2)/σ", gt=0.0, le=1e4)
    region: list[float] = _key([], "a fresh start places the grains only in this rectangle "
                                   "[x0, y0, x1, y1] (empty: the whole box), clear of every "
                                   "[[walls]] wall and inside its inside circles (see "
                                   "granmd/wall_room.py)", unit="σ")

    @field_validator("region")
    @classmethod
    def _rectangle(cls, r):
        if r and (len(r) != 4 or not (r[0] < r[2] and r[1] < r[3])):
            raise ValueError("give [x0, y0, x1, y1] with x0 < x1 and "
                             "y0 < y1 (or [] for the whole box)")
        return r
