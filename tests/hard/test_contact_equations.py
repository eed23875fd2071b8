"""The 2D contact equations of scripts/contact_laws.py, run by hand for the 1000 steps of the
frictional granmd-vs-LAMMPS cross-check cases, against LAMMPS (slow: a Python call per contact
and step). Skips without the ``lammps`` module."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import contact_crosscheck as cc  # noqa: E402
import contact_laws as laws  # noqa: E402
import lammps_reference as ref  # noqa: E402

needs_lammps = pytest.mark.skipif(not ref.lammps_available(),
                                  reason="lammps not importable: pip install '.[clients]' "
                                         "(lammps[mpi], with its MPI library)")


@needs_lammps
@pytest.mark.slow
@pytest.mark.parametrize("name", ["hooke_friction_rolling", "hertz_mindlin"])
def test_the_equations_meet_the_crosscheck_criterion(name):
    """contact_laws.many_grains — the 2D equations with scalar histories, the rolling history
    kept at every change of a contact's owner, the zero-history cap rule — run the frictional
    cross-check cases for their 1000 steps and meet tests/test_lammps_contacts.py's criterion
    against LAMMPS (measured: 2.8e-11 / 3.5e-10 in x, 1.7e-10 / 4.2e-9 in v, 4.0e-10 / 8.1e-9
    in ω, the size of LAMMPS's own summation-order scatter). In Python floats 7–8 s a case (in CI's
    two processes on a busy 2-core machine), 3–4× faster than with numpy on each contact's
    2-vectors (the same numbers bit for bit, measured back to back over 200 steps)."""

    def by_hand(start, _overrides, steps, dt):
        x, v, w, box, size, mass = start
        model = dict(cc.CASES[name][0], dt=dt)
        out = laws.many_grains(x, v, w, box, size * ref.TWO_SIXTH / 2, mass, model, steps)
        return {"positions": out[0], "velocities": out[1], "omega": out[2]}

    case = cc.crosscheck_contacts(by_hand, name)
    assert all(case[k] <= tol for k, tol in cc.TOLERANCE.items()), case
