"""How far the soft grains overlap in contact: a note when the grains are squeezed.

granmd's grains are soft disks (the WCA contact of docs/physics.md): a pile's weight or a hot
gas presses them into each other, and nothing stops a scene from squeezing them far past what
"grains of diameter d" means. In one frame, every pair closer than its contact distance
r_c,ij = (d_i + d_j)/2 is a contact; its distance over r_c,ij is 1 at touch. A median below
1 − NOTE_OVERLAP means the typical contact is squeezed by more than a few per cent: the area
fraction is then ~2·overlap above that of the grains' nominal disks, and lengths counted in
grain diameters (an aperture, a pile's height) are off by as much.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The overlap of the median contact, 1 − r/r_c,ij, from which the analysis says so.
NOTE_OVERLAP = 0.03


@dataclass
class Overlaps:
    """The contacts of one frame: their count and the median and least r/r_c,ij."""

    contacts: int
    median: float = float("nan")
    minimum: float = float("nan")

    def as_dict(self) -> dict:
        return {"contacts": self.contacts, "median_distance_ratio": self.median,
                "min_distance_ratio": self.minimum}


def contact_overlaps(x, diameters, box, periodic: bool) -> Overlaps:
    """The contacts of positions ``x`` [N, 2] (σ) of grains of ``diameters`` [N] (σ) in ``box``
    (Lx, Ly), periodic or closed."""
    from scipy.spatial import cKDTree

    x = np.asarray(x, float)
    d = np.asarray(diameters, float)
    lx, ly = box
    if periodic:
        tree = cKDTree(np.mod(x, [lx, ly]), boxsize=[lx, ly])
    else:
        tree = cKDTree(x)
    pairs = tree.query_pairs(float(d.max()), output_type="ndarray")
    if len(pairs) == 0:
        return Overlaps(0)
    i, j = pairs[:, 0], pairs[:, 1]
    r = x[i] - x[j]
    if periodic:
        r -= np.array([lx, ly]) * np.rint(r / [lx, ly])
    ratio = np.hypot(r[:, 0], r[:, 1]) / (0.5 * (d[i] + d[j]))
    ratio = ratio[ratio < 1.0]
    if ratio.size == 0:
        return Overlaps(0)
    return Overlaps(int(ratio.size), float(np.median(ratio)), float(ratio.min()))


def overlap_note(o: Overlaps, t: float, silo: bool) -> str | None:
    """The note for contacts squeezed past NOTE_OVERLAP (None otherwise), with what to change."""
    if o.contacts == 0 or not o.median < 1.0 - NOTE_OVERLAP:
        return None
    what = ("a lower silo.gravity (in reduced units the same as stiffer contacts: the overlap "
            "grows with the weight a contact carries over the contact stiffness ε/σ²) or a lower "
            "pile" if silo else
            "a lower temperature (system.initial_ke, kicks.desired_ke) or a lower density: the "
            "overlap grows with the kinetic energy over the contact stiffness ε/σ²")
    return (f"overlaps: at t = {t:.6g} the median contact is at {o.median:.3g} of its contact "
            f"distance (d_i + d_j)/2, the closest at {o.minimum:.3g} ({o.contacts} contacts): the "
            f"soft grains are squeezed by more than {100 * NOTE_OVERLAP:.0f} %, so their area "
            f"fraction and lengths in grain diameters are off by as much; for grains that keep "
            f"their size, {what}")
