"""Figures across snapshots and runs (agglodem.plotting.paper), on the synthetic run folder of test_plotting."""

import numpy as np
import pytest
from test_plotting import POSITIONS, R, _is_png, _snapshot_arrays, _write_run

from agglodem.errors import InputError
from agglodem.plotting.paper import (
    _windows,
    contact_load,
    force_network_panels_figure,
    fragment_velocities,
    fragment_velocity_figure,
    fragments_and_time_series,
    save_figure,
    vertical_velocity_figure,
)
from agglodem.plotting.run import network_slice, slice_centre


def test_contact_load_sums_each_bonds_force_magnitude_at_both_ends():
    a = _snapshot_arrays()
    a["bond_tangential_force"] = np.array([[3e-8, 0, 0], [0, 0, 0], [0, 0, 0], [0, 4e-8, 0], [0, 0, 0]])
    load = contact_load(a)
    # bonds 0-1 (P -2e-8, T 3e-8), 1-2 (5e-8), 2-3 (1e-7), 3-4 (P 3e-8, T 4e-8: 5e-8), 0-3 (0)
    b01, b34 = np.hypot(2e-8, 3e-8), 5e-8
    expected = [b01, b01 + 5e-8, 5e-8 + 1e-7, 1e-7 + b34, b34, 0.0, 0.0]
    np.testing.assert_allclose(load, expected, rtol=1e-12, atol=0)


def test_contact_load_without_tangential_forces_is_the_sum_of_normal_force_magnitudes():
    load = contact_load(_snapshot_arrays())
    np.testing.assert_allclose(load[2], 5e-8 + 1e-7, rtol=1e-12)


def test_fragment_velocities_are_mass_weighted_means_over_active_members():
    a = _snapshot_arrays()
    a["radii"] = np.array([R, R, 2 * R, R, R, R, R])
    a["velocities"] = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0, 0, 0], [0, 0, 0],
                                [5.0, 0, 0], [9.0, 9.0, 9.0]])
    sizes, velocity, n_left = fragment_velocities(a)
    assert n_left == 1  # particle 6 left the domain
    assert sizes.tolist() == [5, 1]
    mass = np.array([1, 1, 8, 1, 1.0])  # radius cubed
    np.testing.assert_allclose(velocity[0], (mass[:, None] * a["velocities"][:5]).sum(0) / mass.sum(), rtol=1e-12)
    np.testing.assert_allclose(velocity[1], [5.0, 0, 0])


def test_every_panel_has_the_same_size_and_a_risen_body_gets_a_window_around_it():
    arrays = [_snapshot_arrays(), _snapshot_arrays(shift_z=40 * R), _snapshot_arrays(shift_z=0.1 * R)]

    class Snap:
        def __init__(self, a):
            self.arrays = a

    snaps = [Snap(a) for a in arrays]
    centre = slice_centre(POSITIONS, np.full(len(POSITIONS), R))
    slices = [network_slice(a, centre) for a in arrays]
    xs, zs, moved = _windows(snaps, slices)
    assert len({round(x[1] - x[0], 9) for x in xs}) == 1 and len({round(z[1] - z[0], 9) for z in zs}) == 1
    assert moved == [False, True, False]
    assert zs[0][0] < 0 and zs[2] == zs[0] and xs[2] == xs[0]  # the wall at the foot of the home window
    bottom, top = 1e6 * 40 * R, 1e6 * 44 * R  # the risen slice particles' lowest and highest points [um]
    assert zs[1][0] < bottom and zs[1][1] > top and zs[1][0] > 0


def test_force_network_panels_draw_one_figure_per_run(tmp_path):
    run = _write_run(tmp_path / "run")
    for kinds, across in ((("load",), False), (("load", "tensile", "compressive"), False), (("net",), False),
                          (("net", "load"), True)):
        fig = force_network_panels_figure(run, [0.0, 1e-6, 5e-6], kinds, times_across=across)
        path = tmp_path / f"{'-'.join(kinds)}.png"
        save_figure(fig, path)
        assert _is_png(path)
        visible = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]
        assert len([ax for ax in visible if ax.get_title()]) == 3 * len(kinds)
        limits = {(ax.get_xlim(), round(ax.get_ylim()[1] - ax.get_ylim()[0], 9)) for ax in visible
                  if ax.get_title()}
        assert len(limits) == 1  # fixed axes: one x range and one height span for every panel


def test_force_network_panels_refuse_an_unknown_kind(tmp_path):
    run = _write_run(tmp_path / "run")
    with pytest.raises(InputError, match="load, net, tensile, compressive"):
        force_network_panels_figure(run, [0.0], ("stress",))


def test_fragment_velocity_figure_needs_a_snapshot_at_its_time(tmp_path):
    run = _write_run(tmp_path / "run", snapshot_times=(0.0, 63e-6))
    fig = fragment_velocity_figure([(run, "V = 1 m/s")], 63e-6)
    save_figure(fig, tmp_path / "f10.png")
    assert _is_png(tmp_path / "f10.png")
    with pytest.raises(InputError, match="no snapshot near 47"):
        fragment_velocity_figure([(run, "V = 1 m/s")], 47e-6, vertical=True)


def test_vertical_velocity_and_fragment_figures_of_a_run(tmp_path):
    run = _write_run(tmp_path / "run")
    save_figure(vertical_velocity_figure(run), tmp_path / "f6.png")
    fragments, series = fragments_and_time_series(run)
    save_figure(fragments, tmp_path / "f8a.png")
    save_figure(series, tmp_path / "f8b.png")
    assert all(_is_png(tmp_path / f) for f in ("f6.png", "f8a.png", "f8b.png"))
