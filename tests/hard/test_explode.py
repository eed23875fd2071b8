"""No case can produce a file with non-finite values: a deliberately exploding scene (dt = 0.05
at KE 1000, γ = 0: grains jump 2.2σ a step into each other's cores) through the CLI."""

import pytest

from . import cases


def _check(out):
    d = out.data
    assert d["exit_code"] == 3
    assert len(d["stderr_lines"]) == 1 and d["stderr_lines"][0].startswith("granmd: error: run stopped")
    assert "Traceback" not in "\n".join(d["stderr_lines"])
    assert d["status"] == "fault" and d["fault"]
    assert d["checked"] > 20  # frames, observables, histograms, summary, checkpoint
    assert d["non_finite"] == []


@pytest.mark.slow
def test_ke_jump_guard_stops_the_explosion_before_its_frame_is_written(workdir):
    """With observables every step the KE-jump guard fires at the first exploded step; the file
    keeps only the frames before it."""
    out = cases.explode(workdir)
    _check(out)
    d = out.data
    assert "kinetic-energy jump" in d["fault"] and "dynamics.adaptive" in d["fault"]
    step = int(d["fault"].split("run stopped at step ")[1].split(",")[0])
    assert d["frame_steps"].max() < step
    assert d["vmax"] < 100.0  # the kept frames are the sane start (|v| ≈ 45)


@pytest.mark.slow
def test_the_resolution_check_refuses_it_before_a_file_exists(workdir):
    """With the check on (the default) the scene never starts: exit 2, one line, no file."""
    out = cases.explode(workdir, refuse=True)
    d = out.data
    assert d["exit_code"] == 2 and not __import__("os").path.exists(d["out"])
    assert len(d["stderr_lines"]) == 1
    assert d["stderr_lines"][0].startswith("granmd: error: dynamics.dt = 0.05 does not resolve")


@pytest.mark.slow
def test_frames_between_observations_are_guarded_too(workdir):
    """Observables every 100 steps, frames every step: the KE-jump guard runs before every
    recorded step, so no exploded frame reaches the file and the summary's final_* are those of
    the last recorded observation, not of the exploded state."""
    out = cases.explode(workdir, ("output.observables_every=100",))
    _check(out)
    d = out.data
    assert "kinetic-energy jump" in d["fault"]
    assert d["vmax"] < 100.0
    step = int(d["fault"].split("run stopped at step ")[1].split(",")[0])
    assert d["frame_steps"].max() < step
    assert d["summary"]["final_step"] <= d["frame_steps"].max()
    assert d["summary"]["final_temperature"] < 2000.0  # the start is at T = 1000


@pytest.mark.parametrize("extra", [("guards.ke_jump_factor=0",),
                                   ("guards.ke_jump_factor=0", "output.observables_every=100")])
@pytest.mark.slow
def test_without_the_ke_check_the_box_guard_stops_it_and_the_file_stays_finite(workdir, extra):
    """With the KE check off the next guard, a grain outside the box, stops the run; still exit
    3, status fault, every value in the file finite."""
    out = cases.explode(workdir, extra)
    _check(out)
    assert "grain outside the box" in out.data["fault"]
