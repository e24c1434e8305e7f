"""The engine under the `lammps-jkr` model set against LAMMPS's own runs of two-body cases.

`data/lammps_two_body.csv` holds LAMMPS 29Sep2021's trajectory of `data/in.two_body`
(case 1: an oblique, spinning JKR pair that sticks, slides and breaks in tension;
case 2: an oblique, spinning Hertz sphere on the wall z = 0). Here the same cases run
through `agglodem.Simulation(model="lammps-jkr")`: the production pair and wall loops,
the slot composition and the set-up, not a test integrator.
"""

import dataclasses

import numpy as np
import pytest

import agglodem
from . import lammps_two_body as lmp


def _run(case):
    init = lmp.INITIAL[case]
    # the in.two_body inputs: Tsuji's e as LAMMPS takes it, the particle material for the wall
    material = agglodem.Material(density=lmp.DENSITY, youngs_modulus=lmp.YOUNGS, poisson_ratio=lmp.POISSON,
                                 friction=lmp.FRICTION, restitution=lmp.E_PAIR, surface_energy=lmp.GAMMA,
                                 wall_friction=lmp.FRICTION, wall_restitution=lmp.E_WALL)
    # x_gamma,t as in.two_body gives it (0.911272: sqrt(4 G*/E*), the model's default, to 6 digits)
    model = dataclasses.replace(agglodem.ContactModel.named("lammps-jkr"), tangential_damping_ratio=lmp.DAMP_T)
    n = len(init["x"])
    sim = agglodem.Simulation(init["x"], [lmp.RADIUS] * n, init["v"], material, angular_velocities=init["w"],
                              wall=case == 2, gravity=False, dt=lmp.DT, model=model, threads=1)
    states = [np.hstack([sim.positions, sim.velocities, sim.angular_velocities])]
    for _ in range(lmp.STEPS // lmp.GOLDEN_EVERY):
        sim.run_steps(lmp.GOLDEN_EVERY)
        states.append(np.hstack([sim.positions, sim.velocities, sim.angular_velocities]))
    return np.array(states), sim


@pytest.mark.parametrize("case, tolerance", [
    # pair: the same equations; the JKR radius by another root finder (agree to 1e-13): 3e-14 measured
    (1, 1e-12),
    # wall: in.two_body's wall stiffness 9.066594e7 is 8 G* rounded to 7 digits (1e-7 relative):
    # 2e-8 measured
    (2, 1e-6),
])
def test_engine_reproduces_lammps_two_body_runs(case, tolerance):
    steps, lammps = lmp.read_golden()[case]
    ours, sim = _run(case)
    assert list(steps) == list(range(0, lmp.STEPS + 1, lmp.GOLDEN_EVERY))
    expected = lammps[:, :, 1:10]  # x, v, omega of each particle
    scale = np.max(np.abs(expected), axis=(0, 1))
    error = np.max(np.abs(ours - expected), axis=(0, 1)) / scale
    assert np.all(error < tolerance), f"case {case}: relative error by column (x, v, omega) {error}"


def test_lammps_jkr_breaks_the_pair_at_maximum_tension():
    _, sim = _run(1)
    # the two-body JKR case ends with the bond broken in tension (see data/in.two_body)
    assert sim.bond_break_events == 1 and sim.bonds()["i"].size == 0
