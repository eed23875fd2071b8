"""The effect contract: an effect written in a test module alone, registered with one line, runs
in the kernel, and its observable, budget term and counter reach the output file and the
analysis — no other module names it.

The throw-away effect is a linear drag on every grain, applied after the final half kick:
v → v·exp(−c·dt) (exact for dv/dt = −c v over one step). It books the kinetic energy it
removes, so total_energy + drag_work is conserved to the integrator's accuracy.
"""

import numpy as np
import pytest

from granmd import effects
from granmd.effects.base import Effect, Observable
from granmd.engine.hooks import assemble
from granmd.engine.structure import slot_tables
from granmd.errors import GranmdError
from granmd.io.reader import RunFile
from granmd.analysis.budget import EnergyBudget
from granmd.jit import jit
from conftest import run_scene, scene

DRAG = 0.5


class ConstantDrag(Effect):
    name = "test_drag"
    params = ("drag",)
    counters = ("drag_steps",)
    accumulators = ("drag_work",)
    observables = (Observable("drag_work", "ε", "kinetic energy the drag removed",
                              "accumulator", budget_sign=+1.0),)

    @staticmethod
    def enabled(scene):
        return True

    def parameter_values(self, scene):
        return {"drag": DRAG}

    def end_of_step(self, s, scene):
        I_C = s.prm["drag"]
        A_DT = s.accumulator["dt_current"]
        A_W = s.accumulator["drag_work"]
        C_N = s.counter["drag_steps"]

        @jit(inline="always")
        def drag(step, x, v, mass, prm, state, facc, icnt, events):
            k = np.exp(-prm[I_C] * facc[A_DT])
            removed = 0.0
            for i in range(v.shape[0]):
                before = 0.5 * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
                v[i, 0] *= k
                v[i, 1] *= k
                removed += before - 0.5 * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
            facc[A_W] += removed
            icnt[C_N] += 1

        return drag


@pytest.fixture
def with_drag(monkeypatch):
    monkeypatch.setattr(effects, "REGISTRY", effects.REGISTRY + [ConstantDrag])


@pytest.mark.slow
def test_a_registered_effect_reaches_the_file_and_the_budget(with_drag, tmp_path):
    sc = scene("dynamics.damping=0", "run.steps=4000", "output.steps_per_display=1000",
               path=tmp_path / "drag.h5")
    result = run_scene(sc)
    assert result.status == "complete"
    with RunFile(tmp_path / "drag.h5") as run:
        assert run.budget_signs() == {"drag_work": 1.0}
        work = run.observable("drag_work").value
        ke = run.observable("kinetic_energy").value
        # the drag removed most of the gas's energy: e^(−2·0.5·4) of KE is left, ~2 %
        assert work[-1] > 0.9 * ke[0] and ke[-1] < 0.05 * ke[0]
        budget = EnergyBudget().compute(run)
        # total_energy + drag_work is conserved to VV's collision error (≈ 1e-4 of E at
        # dt = 0.001, KE 10; see test_dynamics) — the drag's own booking is exact to rounding
        assert abs(budget.drift) / abs(budget.conserved[0]) < 1e-3
        assert run.group_attrs("/granmd/counters")["drag_steps"] == 4000


@pytest.mark.slow
def test_without_the_registry_line_the_kernel_has_no_drag(tmp_path):
    sc = scene("dynamics.damping=0", "run.steps=10", path=tmp_path / "plain.h5")
    run_scene(sc)
    with RunFile(tmp_path / "plain.h5") as run:
        assert not run.has_observable("drag_work")


class SecondWall(Effect):
    name = "test_second_wall"

    @staticmethod
    def enabled(scene):
        return True

    def wall(self, s, scene):
        raise AssertionError("never built")


def test_two_providers_of_a_single_hook_are_refused():
    sc = scene("silo.enabled=true")
    chosen = [cls() for cls in effects.REGISTRY if cls.enabled(sc)] + [SecondWall()]
    with pytest.raises(GranmdError, match="walls, test_second_wall all provide the 'wall' hook"):
        assemble(chosen, slot_tables(chosen), sc)
