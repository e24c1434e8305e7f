"""Figures of a run folder (agglodem.plotting.run) and `agglodem plot`, on a synthetic run folder."""

import json
import sys
import types
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from agglodem.cli.main import main
from agglodem.errors import InputError
from agglodem.io.hdf5_state import write_state
from agglodem.io.timeseries import TimeSeriesWriter
from agglodem.plotting.run import (
    fragment_colours,
    mean_coordination,
    network_slice,
    plot_run,
    select_snapshots,
    slice_centre,
)

R = 1e-6  # primary radius [m]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
CONTACT_TIME = 1e-7  # [s] after release

# Seven primaries; the centre plane is y = 0. Particles 0-3 lie within two radii of it,
# 4 and 5 do not, 6 is within it but has left the domain.
POSITIONS = np.array([
    [0.0, 0.0, R],
    [2 * R, 1.5 * R, R],
    [4 * R, -2.0 * R, R],  # on the slab face: included
    [0.0, 0.5 * R, 3 * R],
    [2 * R, 2.5 * R, 3 * R],  # half a radius outside
    [4 * R, -8.0 * R, 3 * R],
    [0.0, 0.0, 9 * R],
])
ACTIVE = np.array([True, True, True, True, True, True, False])
# bonds: 0-1 tensile, 1-2 compressive, 2-3 compressive, 3-4 (4 outside), 0-3 at P = 0
BOND_I = np.array([0, 1, 2, 3, 0])
BOND_J = np.array([1, 2, 3, 4, 3])
BOND_FORCE = np.array([-2e-8, 5e-8, 1e-7, 3e-8, 0.0])
CONTACT_FORCE = np.array([3e-8, 6e-8, 1e-7, 0.0, 2e-8, 0.0, 0.0])


def _snapshot_arrays(shift_z=0.0):
    positions = POSITIONS + [0.0, 0.0, shift_z]
    return {
        "positions": positions,
        "radii": np.full(len(POSITIONS), R),
        "velocities": np.zeros_like(positions),
        "contact_force": CONTACT_FORCE,
        "fragment_id": np.array([0, 0, 0, 0, 0, 1, 2]),
        "bond_i": BOND_I,
        "bond_j": BOND_J,
        "bond_normal_force": BOND_FORCE,
        "active": ACTIVE,
    }


def _write_run(folder, snapshot_times=(0.0, 1e-6, 5e-6)):
    """A run folder as `impact` writes it, small enough to plot in a second."""
    folder.mkdir()
    n = len(POSITIONS)
    columns = {"time_s": "s", "coordination_number": "1", "coordination_number_largest": "1",
               "n_fragments": "1", "largest_fragment_size": "1", "broken_off_fraction": "1",
               "primary_fraction": "1", "damage_ratio": "1", "normalised_vertical_velocity": "1",
               "kinetic_energy_translational_j": "J", "kinetic_energy_rotational_j": "J",
               "wall_force_z_n": "N", "n_wall_contacts": "1", "bond_break_events": "1", "n_active": "1"}
    with TimeSeriesWriter(folder / "timeseries.h5", columns,
                          attrs={"velocity_m_s": 1.0, "surface_energy_j_m2": 0.02,
                                 "contact_time_s": CONTACT_TIME}) as writer:
        for k, t in enumerate(np.linspace(0.0, 6e-6, 13)):
            writer.append(time_s=t, coordination_number=2.0 - 0.05 * k, coordination_number_largest=2.2,
                          n_fragments=1 + k // 4, largest_fragment_size=n - k // 4, broken_off_fraction=k / 40,
                          primary_fraction=k / 60, damage_ratio=k / 30, normalised_vertical_velocity=-1 + k / 10,
                          kinetic_energy_translational_j=1e-12, kinetic_energy_rotational_j=0.0,
                          wall_force_z_n=0.0, n_wall_contacts=1, bond_break_events=k, n_active=n)
    (folder / "snapshots").mkdir()
    units = {"contact_force": "N", "fragment_id": "1", "bond_i": "1", "bond_j": "1",
             "bond_normal_force": "N", "active": "1"}
    for k, t in enumerate(snapshot_times):
        write_state(folder / "snapshots" / f"snapshot_{k:04d}.h5", "snapshot", _snapshot_arrays(0.1 * R * k),
                    attrs={"time_s": CONTACT_TIME + t, "time_after_contact_s": t}, units=units)
    pd.DataFrame({"fragment": [0, 1, 2], "size": [5, 1, 1]}).to_csv(folder / "fragments.csv", index=False)
    (folder / "summary.json").write_text(json.dumps({
        "regime": "pancaking", "velocity_m_s": 1.0, "surface_energy_j_m2": 0.02, "n_particles": n,
        "first_contact_time_s": CONTACT_TIME}))
    return folder


def _is_png(path):
    return path.is_file() and path.stat().st_size > 1000 and path.read_bytes()[:8] == PNG_SIGNATURE


# --- the force-network slice -----------------------------------------------------------------


def test_force_network_slice_is_two_primary_diameters_thick_about_the_centre_plane():
    network = network_slice(_snapshot_arrays(), centre=np.zeros(3))
    assert network.particles.tolist() == [0, 1, 2, 3]  # 4, 5 outside |y| <= 2R; 6 left the domain
    assert network.particle_force.tolist() == CONTACT_FORCE[:4].tolist()


def test_force_network_slice_splits_in_slice_bonds_into_tensile_and_compressive():
    network = network_slice(_snapshot_arrays(), centre=np.zeros(3))
    assert network.tensile_bonds.tolist() == [0]  # P < 0
    assert network.compressive_bonds.tolist() == [1, 2]  # P > 0; 3-4 leaves the slab, 0-3 has P = 0


def test_force_network_slice_follows_the_centre_plane():
    network = network_slice(_snapshot_arrays(), centre=np.array([0.0, -8.0 * R, 0.0]))
    assert network.particles.tolist() == [5]


def test_slice_centre_is_the_centre_of_volume_of_the_active_particles():
    positions = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [100.0, 0.0, 0.0]])
    radii = np.array([2.0, 1.0, 1.0])
    centre = slice_centre(positions, radii, active=[True, True, False])
    assert centre[0] == pytest.approx(3.0 / 9.0, rel=1e-12)  # weights r^3 = 8, 1


def test_mean_coordination_counts_each_bond_at_both_ends():
    assert mean_coordination(_snapshot_arrays()) == pytest.approx(2 * 5 / 7, rel=1e-12)


def test_select_snapshots_takes_the_nearest_snapshot_to_each_time():
    times = [0.0, 0.25e-6, 0.5e-6, 20e-6]
    assert select_snapshots(times) == [0, 1, 2, 3]
    assert select_snapshots(times, [0.3e-6, 1e-3, 0.26e-6]) == [1, 3]
    assert select_snapshots(times, []) == []


def test_largest_fragment_and_primaries_get_their_own_colours():
    colours = fragment_colours(np.array([0, 0, 1, 1, 2, 3]))  # sizes 2, 2, 1, 1
    assert np.allclose(colours[0], colours[1])
    assert not np.allclose(colours[0], colours[2])
    assert np.allclose(colours[4], colours[5])  # both primaries grey
    assert np.allclose(colours[4, :3], colours[4, 0])  # grey: r = g = b


# --- plot_run --------------------------------------------------------------------------------


def test_plot_run_writes_every_figure_of_a_run_folder(tmp_path):
    run = _write_run(tmp_path / "run")
    written = plot_run(run)
    names = [p.name for p in written]
    assert names == ["timeseries.png", "fragments.png", "force_network_0000.png", "force_network_0001.png",
                     "force_network_0002.png"]
    assert all(p.parent == run / "figures" and _is_png(p) for p in written)
    assert sorted(p.name for p in (run / "figures").iterdir()) == sorted(names)  # no temporary files left


def test_plot_run_draws_the_force_network_nearest_to_requested_times(tmp_path):
    run = _write_run(tmp_path / "run")
    written = plot_run(run, times=[0.9e-6], log_time=True)
    assert [p.name for p in written] == ["timeseries.png", "fragments.png", "force_network_0001.png"]
    assert all(_is_png(p) for p in written)


def test_plot_run_refuses_a_folder_that_is_not_a_run(tmp_path):
    with pytest.raises(InputError, match="not a run folder"):
        plot_run(tmp_path)
    with pytest.raises(InputError, match="does not exist"):
        plot_run(tmp_path / "missing")


# --- agglodem plot ---------------------------------------------------------------------------


def test_plot_command_prints_the_files_it_wrote(tmp_path):
    run = _write_run(tmp_path / "run")
    result = CliRunner().invoke(main, ["plot", str(run), "--times", "0,5e-6"])
    assert result.exit_code == 0, result.output
    printed = result.output.split()
    assert [p.rsplit("/", 1)[-1] for p in printed] == ["timeseries.png", "fragments.png",
                                                       "force_network_0000.png", "force_network_0002.png"]


def test_plot_command_on_a_folder_that_is_not_a_run_exits_2_with_one_line(tmp_path):
    result = CliRunner().invoke(main, ["plot", str(tmp_path)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "not a run folder" in lines[0]


def test_plot_command_hands_a_study_to_plot_study(tmp_path, monkeypatch):
    (tmp_path / "study.toml").write_text("")
    calls = []
    fake = types.ModuleType("agglodem.plotting.study")
    fake.plot_study = lambda folder: calls.append(folder) or [folder / "figures" / "regime_map.png"]
    monkeypatch.setitem(sys.modules, "agglodem.plotting.study", fake)
    result = CliRunner().invoke(main, ["plot", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert calls == [tmp_path] and "regime_map.png" in result.output


def test_plot_command_says_when_study_plots_are_missing(tmp_path, monkeypatch):
    (tmp_path / "results.csv").write_text("velocity_m_s\n1.0\n")
    monkeypatch.setitem(sys.modules, "agglodem.plotting.study", None)  # import fails as if absent
    result = CliRunner().invoke(main, ["plot", str(tmp_path)])
    assert result.exit_code == 2
    assert "study plots are not available yet" in result.output


def test_reproducibility_figure_shows_the_papers_gamma_when_it_was_repeated(tmp_path):
    import pandas as pd

    from agglodem.plotting.study import StudyData, reproducibility_figure

    table = pd.read_csv(Path(__file__).parents[1] / "docs" / "regime-map-200us" / "results.csv")
    base = table[(table["surface_energy_j_m2"] == 0.02) & (table["velocity_m_s"] == 1.0)]
    repeats = pd.concat([base.assign(rotation=r, point=f"{base['point'].iloc[0]}_r{r}") for r in (1, 2, 3)])
    pd.concat([table, repeats]).to_csv(tmp_path / "results.csv", index=False)
    titles = [ax.get_title() for ax in reproducibility_figure(StudyData(tmp_path)).axes if ax.get_title()]
    assert titles and all(t.startswith("γ = 0.02 J/m²") for t in titles)  # not the gamma = 1 rebounds


def test_the_largest_fragments_coordination_is_drawn_only_while_it_is_a_body():
    from agglodem.io.timeseries import TimeSeries
    from agglodem.plotting.run import MIN_BODY_PRIMARIES, timeseries_figure

    # a shattered run: the largest fragment goes from the whole agglomerate to a dimer and a primary in turn
    largest = np.array([60, 60, 30, 2, 1, 2, 1, 2], dtype=float)
    coordination_largest = np.array([4.1, 4.1, 3.0, 1.0, 0.0, 1.0, 0.0, 1.0])
    n = largest.size
    columns = {"time_s": np.arange(n) * 1e-6, "n_active": np.full(n, 60.0), "largest_fragment_size": largest,
               "coordination_number": np.linspace(4.1, 0.5, n), "coordination_number_largest": coordination_largest,
               "primary_fraction": np.linspace(0, 0.9, n), "broken_off_fraction": 1 - largest / 60}
    fig = timeseries_figure(TimeSeries(columns, {k: "" for k in columns}, {}), 0.0, "shattering · V = 5 m/s")
    assert fig._suptitle.get_text() == "shattering · V = 5 m/s"  # the run's label, not the legend's
    ax_d = next(a for a in fig.axes if a.get_title().startswith("(d)"))
    drawn = next(line for line in ax_d.get_lines() if line.get_label().startswith("largest fragment"))
    y = np.asarray(drawn.get_ydata(), dtype=float)
    body = largest >= MIN_BODY_PRIMARIES
    assert np.array_equal(y[body], coordination_largest[body]) and np.isnan(y[~body]).all()


def test_the_regime_map_rings_each_point_the_cap_ended_unsettled(tmp_path):
    import pandas as pd

    from agglodem.plotting.study import StudyData, regime_map_figure

    table = pd.read_csv(Path(__file__).parents[1] / "docs" / "regime-map-200us" / "results.csv")
    table = table[table["rotation"] == 0].head(6).copy()
    table["settled"] = [True, False, True, False, False, True]
    table.to_csv(tmp_path / "results.csv", index=False)
    ax = regime_map_figure(StudyData(tmp_path)).axes[0]
    rings = [c for c in ax.collections if len(c.get_facecolors()) == 0 or not c.get_facecolors()[:, 3].any()]
    ringed = sorted(tuple(c.get_offsets()[0]) for c in rings if c.get_sizes()[0] > 100)
    expected = sorted(zip(table["surface_energy_j_m2"][~table["settled"]], table["velocity_m_s"][~table["settled"]]))
    assert ringed == [tuple(map(float, e)) for e in expected]
    assert any("not settled" in t.get_text() for t in ax.get_legend().get_texts())
