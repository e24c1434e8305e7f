"""What a new user got wrong, each answered by one line that says what to change (exit status 2,
no traceback, nothing half-written): units, impossible values, damaged files, dry runs that
check what a run checks, flag combinations, reruns, unfinished runs, Ctrl-C (issue 19, item 3).

Impacts use the golden 60-primary agglomerate (tests/data/golden), a few microseconds long.
"""

import json
import shlex
import shutil
import signal
import subprocess
import sys
import time
import warnings

import pytest
from click.testing import CliRunner

import agglodem
from agglodem.cli.main import main
from agglodem.errors import FileFormatError, InputError, SettingWarning
from agglodem.setups import agglomerate as prep
from agglodem.setups.agglomerate import PreparationSettings, iter_family, load_agglomerate
from agglodem.setups.impact import ImpactSettings, wall_overlap_limit_speed
from golden_cases import agglomerate_path

AGGLOMERATE = agglomerate_path(0.02)
#: A short impact: the agglomerate reaches the wall and a snapshot is taken after contact.
SHORT = ["--velocity", "1", "--end-time", "3e-6", "--no-figures"]


def invoke(*args):
    return CliRunner().invoke(main, [str(a) for a in args])


def one_error(result):
    """The single `error:` line of a CLI call that failed cleanly (status 2, no traceback)."""
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and isinstance(result.exception, SystemExit)
    errors = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, result.output
    return errors[0]


# --- units: diameter and velocity ---------------------------------------------------------------


def test_a_diameter_in_micrometres_is_refused_saying_it_is_in_metres(tmp_path):
    result = invoke("build", "-N", "30", "-g", "0.02", "--diameter", "5", "-o", tmp_path / "a.h5")
    line = one_error(result)
    assert "diameter is in metres: 5 m; did you mean 5e-06 m (5 µm)?" in line
    assert list(tmp_path.iterdir()) == []


def test_the_api_refuses_an_impossible_diameter_and_warns_outside_the_advised_range():
    with pytest.raises(InputError, match="did you mean 5e-06 m"):
        iter_family([0.02], n_particles=30, diameter=5.0)
    with pytest.raises(InputError, match="cannot be prepared: .*quiet_time"):
        iter_family([0.02], n_particles=30, diameter=1e-2)  # no likely unit: what to change instead
    with pytest.warns(SettingWarning, match=r"diameter = 0.005 m is outside \[1e-07, 0.001\] m"):
        iter_family([0.02], n_particles=30, diameter=5e-3)  # checked when called, built when iterated
    with warnings.catch_warnings():
        warnings.simplefilter("error", SettingWarning)
        iter_family([0.02], n_particles=30, diameter=5e-6)


def test_a_velocity_outside_the_papers_range_warns_with_the_unit_it_was_likely_in():
    with pytest.warns(SettingWarning, match=r"velocity = 20 m/s is outside \[0.002, 5\] m/s.*0.2 m/s \(20 cm/s\)"):
        ImpactSettings(velocity=20.0)
    with pytest.warns(SettingWarning, match="velocity = 0.001 m/s is outside"):
        ImpactSettings(velocity=0.001)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SettingWarning)
        ImpactSettings(velocity=5.0)
        ImpactSettings(velocity=0.002)
    # just past a bound: meant as written, so no other unit is offered, and the value shows its excess
    for v, shown in ((6.0, "6"), (5.000000005, "5.000000005")):
        with pytest.warns(SettingWarning) as caught:
            ImpactSettings(velocity=v)
        message = str(caught[0].message)
        assert message.startswith(f"velocity = {shown} m/s is outside [0.002, 5] m/s") and "did you mean" not in message


def test_an_impossible_velocity_is_refused_before_anything_is_written_and_a_rerun_works(tmp_path):
    out = tmp_path / "run"
    line = one_error(invoke("impact", AGGLOMERATE, "--velocity", "500", "--no-figures", "--output", out))
    assert "velocity = 500 m/s cannot work" in line and "did you mean 5 m/s (500 cm/s)?" in line
    assert "warning:" not in invoke("impact", AGGLOMERATE, "--velocity", "500", "--output", out).output  # the error says it
    assert not out.exists()
    with pytest.raises(InputError, match="cannot work"):
        agglodem.impact(AGGLOMERATE, 500.0)
    assert 90 < wall_overlap_limit_speed(2.5e-6, load_agglomerate(AGGLOMERATE).material) < 100
    result = invoke("impact", AGGLOMERATE, *SHORT, "--output", out)
    assert result.exit_code == 0, result.output
    assert (out / "summary.json").is_file()


def test_a_run_that_fails_midway_leaves_nothing_so_that_a_rerun_works(tmp_path):
    out = tmp_path / "run"
    # a box narrower than the agglomerate: every particle is out of it at the first sample
    line = one_error(invoke("impact", AGGLOMERATE, *SHORT, "--domain-half-width", "1e-7", "--output", out))
    assert "every particle has left the domain" in line and "--domain-half-width" in line
    assert f"nothing was kept in {out}" in line
    assert not out.exists()
    out.mkdir()  # a folder that was there before stays, emptied of the run's files
    one_error(invoke("impact", AGGLOMERATE, *SHORT, "--domain-half-width", "1e-7", "--output", out))
    assert out.is_dir() and list(out.iterdir()) == []
    result = invoke("impact", AGGLOMERATE, *SHORT, "--output", out)  # no --overwrite needed
    assert result.exit_code == 0, result.output


# --- the preparation does not hold together ----------------------------------------------------


def test_an_agglomerate_that_does_not_hold_together_is_not_written_and_the_build_fails(tmp_path):
    out = tmp_path / "a.h5"
    result = invoke("build", "-N", "30", "-g", "0.02", "--diameter", "5e-3", "--threads", "1", "--no-progress",
                    "-o", out)
    line = one_error(result)
    assert "warning: diameter = 0.005 m is outside [1e-07, 0.001] m" in result.output
    assert "DOES NOT hold together: not written" in result.output
    assert "gamma = 0.02 J/m^2 does not hold together" in line and "use smaller primaries" in line
    assert list(tmp_path.iterdir()) == []


# --- damaged files -----------------------------------------------------------------------------


def test_a_truncated_agglomerate_file_is_one_line_naming_it(tmp_path):
    cut = tmp_path / "cut.h5"
    shutil.copy(AGGLOMERATE, cut)
    with open(cut, "r+b") as f:
        f.truncate(cut.stat().st_size // 2)
    with pytest.raises(FileFormatError, match="is not a complete agglomerate file"):
        load_agglomerate(cut)
    line = one_error(invoke("impact", cut, *SHORT, "--output", tmp_path / "run"))
    assert f"{cut} is not a complete agglomerate file" in line and "rebuild it" in line
    assert not (tmp_path / "run").exists()


# --- study: a dry run checks what a run checks -------------------------------------------------


@pytest.mark.parametrize("edit, message", [
    ("[run]\ndt_s = 1e-6", "[run] dt_s = 1.000e-06 s exceeds the Rayleigh time"),
    ("[agglomerate]\ndiameter_m = 5", "[agglomerate] diameter_m is in metres: 5 m; did you mean 5e-06 m"),
    ("[axes]\nvelocities_m_s = [0.2, 500]\nsurface_energies_j_m2 = [0.01]", "velocities_m_s = 500 m/s cannot work"),
])
def test_study_dry_run_refuses_what_every_point_would_fail_on(tmp_path, edit, message):
    study = tmp_path / "s.toml"
    study.write_text('preset = "quick"\nrepeats = []\n' + edit)
    line = one_error(invoke("study", study, "--output", tmp_path / "out", "--dry-run"))
    assert message in line
    assert not (tmp_path / "out").exists()


def test_study_dry_run_checks_the_folder_as_a_run_does(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    line = one_error(invoke("study", "--preset", "quick", "--output", out, "--dry-run"))
    assert "holds no study.toml" in line


def test_velocities_in_cm_per_s_name_the_axes_the_user_wrote_not_the_presets_repeats(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text('preset = "default"\n[axes]\nvelocities_m_s = [20, 50]\nsurface_energies_j_m2 = [0.02, 1.0]\n')
    result = invoke("study", study, "--output", tmp_path / "out", "--dry-run")
    line = one_error(result)
    assert "repeats[0]" not in line
    assert "[axes] velocities_m_s [20.0, 50.0] leaves out [1.0, 3.0, 5.0]" in line
    assert "did you mean [0.2, 0.5] m/s ([20, 50] cm/s)?" in line
    # what the message offers works (no repeats); such speeds can work, so they are warned about
    study.write_text('preset = "default"\nrepeats = []\n[axes]\nvelocities_m_s = [20, 50]\n'
                     'surface_energies_j_m2 = [0.02, 1.0]\n')
    result = invoke("study", study, "--output", tmp_path / "out", "--dry-run")
    assert result.exit_code == 0, result.output
    assert "warning: [axes] velocities_m_s = 20 m/s is outside [0.002, 5] m/s" in result.output
    assert "did you mean 0.5 m/s (50 cm/s)?" in result.output
    assert "# 4 points, 0 finished, 4 to run" in result.output


# --- flags and reruns --------------------------------------------------------------------------


def test_overwrite_and_resume_together_are_refused(tmp_path):
    line = one_error(invoke("impact", AGGLOMERATE, *SHORT, "--output", tmp_path / "run", "--overwrite", "--resume"))
    assert "--overwrite" in line and "--resume" in line and "pick one" in line
    assert not (tmp_path / "run").exists()
    with pytest.raises(InputError, match="pick one"):
        agglodem.impact(AGGLOMERATE, 1.0, output=tmp_path / "run", overwrite=True, resume=True)


def test_a_second_demo_in_the_same_folder_reuses_the_first(tmp_path, monkeypatch):
    from agglodem.cli import demo
    from agglodem.setups import impact as impact_module

    fast = dict(packing_min_time=4e-6, packing_max_time=12e-6, ramp_time=4e-6, ramp_updates=8, relax_min_time=0.0,
                relax_max_time=4e-6, quiet_time=2e-6, check_interval=2e-6)

    class Fast(PreparationSettings):
        def __init__(self, **kwargs):
            super().__init__(**{**fast, **kwargs})

    real_impact = impact_module.impact
    monkeypatch.setattr(prep, "PreparationSettings", Fast)
    monkeypatch.setattr(impact_module, "impact", lambda *a, **k: real_impact(*a, end_time=3e-6, **k))
    monkeypatch.setattr(demo, "DEMO_CASES", ((1.0, 0.2),))
    monkeypatch.setattr("agglodem.plotting.run.plot_run", lambda run_dir: [])
    out = tmp_path / "demo"
    args = ["demo", "--particles", "30", "--threads", "1", "--output", out]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        first = invoke(*args)
        assert first.exit_code == 0, first.output
        second = invoke(*args)
        assert second.exit_code == 0, second.output
        assert "reusing the agglomerates of an earlier demo" in second.output
        assert "reusing the finished run" in second.output
        third = invoke(*args, "--overwrite")
        assert third.exit_code == 0, third.output
        assert "replacing the earlier demo" in third.output and "building" in third.output
    summary = json.loads((out / "impact_g1_v0.2" / "summary.json").read_text())
    assert summary["velocity_m_s"] == 0.2


# --- unfinished runs: plot, Ctrl-C -------------------------------------------------------------


def _cli(*args):
    return [sys.executable, "-m", "agglodem.cli.main", *map(str, args)]


def _signals_default():
    """In the child: Ctrl-C and SIGTERM at their defaults. pytest started in the background of a
    script inherits SIGINT ignored, and a run leaves an ignored signal ignored, as it should."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_stops_an_impact_at_a_checkpoint_and_prints_the_command_that_resumes_it(tmp_path, stop):
    """Ctrl-C, and SIGTERM as a batch job's time limit sends it, stop the run at a checkpoint."""
    out = tmp_path / "run"
    proc = subprocess.Popen(_cli("impact", AGGLOMERATE, "--velocity", "1", "--end-time", "10e-6", "--rotation-seed",
                                 "2", "--no-figures", "--output", out),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_signals_default)
    deadline = time.monotonic() + 120
    while (not (out / "snapshots" / "snapshot_0001.h5").exists() and proc.poll() is None
           and time.monotonic() < deadline):
        time.sleep(0.02)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(stop)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert (out / "checkpoint.h5").is_file() and not (out / "summary.json").exists()
    line = next(line for line in stderr.splitlines() if line.startswith("interrupted at t = "))
    assert f"checkpoint written to {out / 'checkpoint.h5'}; continue with: agglodem impact " in line
    command = shlex.split(line.split("continue with: ", 1)[1])
    assert command[-1] == "--resume" and "--overwrite" not in command
    resumed = invoke(*command[1:])  # in this process: no second start-up
    assert resumed.exit_code == 0, resumed.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "end time reached" and summary["rotation_seed"] == 2
    assert not (out / "checkpoint.h5").exists()


def test_plot_of_a_run_that_did_not_finish_says_so(tmp_path):
    out = tmp_path / "run"
    assert invoke("impact", AGGLOMERATE, *SHORT, "--output", out).exit_code == 0
    (out / "summary.json").unlink()  # as a run that failed or was stopped leaves it
    result = invoke("plot", out)
    assert result.exit_code == 0, result.output
    assert f"warning: {out} holds no summary.json: the run did not finish" in result.output
    assert (out / "figures" / "fragments.png").is_file()
