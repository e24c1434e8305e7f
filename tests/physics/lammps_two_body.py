"""Two-body impacts with the `lammps-jkr` kernels, and LAMMPS's run of the same cases.

`simulate(case)` integrates `data/in.two_body` (case 1: two spheres, oblique JKR collision;
case 2: one sphere, oblique spinning Hertz impact on the wall z = 0) with LAMMPS's velocity
Verlet (fix nve/sphere) and the kernels of agglodem.physics.contact.lammps_jkr. `run_lammps`
runs the input with `lmp`. `python tests/physics/lammps_two_body.py` rewrites the golden file
data/lammps_two_body.csv from LAMMPS (see its header).
"""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from agglodem.physics.contact.lammps_jkr import (
    hertz_critical_normal_force,
    jkr_critical_normal_force,
    jkr_in_contact,
    linear_mindlin_step,
    pair_effective_modulus,
    pair_tangential_stiffness_factor,
    tsuji_damping_coefficient,
    tsuji_damping_prefactor,
    tsuji_stiffness,
    wall_effective_modulus_2021,
)
from agglodem.physics.contact.normal import (
    MAX_TENSION_OVERLAP_RATIO,
    critical_overlap,
    hertz_normal_force,
    jkr_contact_radius,
    jkr_normal_force,
    pull_off_force,
    zero_load_radius,
)

DATA = Path(__file__).parent / "data"
INPUT = DATA / "in.two_body"
GOLDEN = DATA / "lammps_two_body.csv"
#: Dump columns: id x y z vx vy vz omegax omegay omegaz fx fy fz tqx tqy tqz.
COLUMNS = 16
GOLDEN_EVERY = 20

# the values of data/in.two_body
RADIUS, DENSITY, YOUNGS, POISSON, GAMMA = 2.5e-6, 1490.0, 1.0e8, 0.29, 0.02
E_PAIR, E_WALL, DAMP_T, FRICTION = 0.929199, 0.862122, 0.911272, 0.3
WALL_E_INPUT, WALL_KT = 7.751938e7, 9.066594e7
DT, STEPS = 1.0e-9, 800
INITIAL = {
    1: dict(x=[[0.0, 0.0, 0.0], [5.03e-6, 0.8e-6, 0.2e-6]], v=[[0.6, 0.5, -0.3], [-0.6, -0.3, 0.2]],
            w=[[1.0e4, -2.0e4, 3.0e4], [-2.0e4, 0.5e4, 1.0e4]]),
    2: dict(x=[[0.0, 0.0, 2.55e-6]], v=[[0.3, 0.1, -1.0]], w=[[2.0e4, 0.0, -1.0e4]]),
}


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


class _Pair:
    """Forces of the JKR pair (case 1), with its history (bonded flag, 3 floats)."""

    def __init__(self, mass):
        self.r_star = RADIUS / 2.0
        self.m_star = mass / 2.0
        self.e_star = pair_effective_modulus(YOUNGS, POISSON)
        self.g_star = pair_tangential_stiffness_factor(YOUNGS, POISSON) / 8.0
        self.p_c = pull_off_force(GAMMA, self.r_star)
        self.a0 = zero_load_radius(self.p_c, self.r_star, self.e_star)
        self.break_overlap = MAX_TENSION_OVERLAP_RATIO * critical_overlap(self.p_c, self.r_star, self.e_star)
        self.alpha_n = tsuji_damping_coefficient(E_PAIR)
        self.bonded = False
        self.h = np.zeros(3)
        self.sliding = []  # per contact step

    def forces(self, x, v, w):
        f, t = np.zeros((2, 3)), np.zeros((2, 3))
        d = x[1] - x[0]
        dist = math.sqrt(d @ d)
        overlap = 2.0 * RADIUS - dist
        if not jkr_in_contact(overlap, self.bonded, self.break_overlap):
            self.bonded, self.h = False, np.zeros(3)
            return f, t
        self.bonded = True
        n = d / dist
        a = jkr_contact_radius(overlap, self.a0, self.r_star)
        p = jkr_normal_force(a, self.a0, self.r_star, self.e_star)
        vr = v[0] - v[1]
        rate = vr @ n
        eta = tsuji_damping_prefactor(self.alpha_n, self.m_star, tsuji_stiffness(self.e_star, a))
        # LAMMPS's arms in the velocity are the radii (pair_granular.cpp:395-402)
        vt = vr - rate * n + _cross(RADIUS * w[0] + RADIUS * w[1], n)
        out = linear_mindlin_step(*self.h, *n, *(vt * DT), a, self.g_star, DAMP_T * eta, *vt, FRICTION,
                                  jkr_critical_normal_force(p, self.p_c))
        self.h = np.array(out[:3])
        self.sliding.append(out[6])
        ft = np.array(out[3:6])
        f[0] = -(p + eta * rate) * n + ft
        f[1] = -f[0]
        # ... and R - alpha/2 in the torques (pair_granular.cpp:663, 693)
        t[0] = t[1] = (RADIUS - 0.5 * overlap) * _cross(n, ft)
        return f, t


class _Wall:
    """Forces of the Hertz wall z = 0 (case 2): E* and k_t as 2021's fix wall/gran forms them."""

    def __init__(self, mass):
        self.m_star = mass
        self.e_star = wall_effective_modulus_2021(WALL_E_INPUT, POISSON)
        self.g_star = WALL_KT / 8.0  # k_t = 8 G* a with the explicit stiffness 8 G*
        self.alpha_n = tsuji_damping_coefficient(E_WALL)
        self.h = np.zeros(3)
        self.sliding = []

    def forces(self, x, v, w):
        f, t = np.zeros((1, 3)), np.zeros((1, 3))
        overlap = RADIUS - x[0, 2]
        if overlap < 0.0:  # fix_wall_gran.cpp:680: contact while r <= R
            self.h = np.zeros(3)
            return f, t
        n = np.array([0.0, 0.0, -1.0])
        a = math.sqrt(RADIUS * overlap)
        p = hertz_normal_force(overlap, RADIUS, self.e_star)
        rate = v[0] @ n
        eta = tsuji_damping_prefactor(self.alpha_n, self.m_star, tsuji_stiffness(self.e_star, a))
        fd = eta * rate
        vt = v[0] - rate * n + _cross(RADIUS * w[0], n)
        out = linear_mindlin_step(*self.h, *n, *(vt * DT), a, self.g_star, DAMP_T * eta, *vt, FRICTION,
                                  hertz_critical_normal_force(p, fd))
        self.h = np.array(out[:3])
        self.sliding.append(out[6])
        ft = np.array(out[3:6])
        f[0] = -(p + fd) * n + ft
        t[0] = RADIUS * _cross(n, ft)  # the wall's arm is R (fix_wall_gran.cpp:1512)
        return f, t


def simulate(case):
    """(steps, states [step, particle, 16 dump columns], sliding flag of each contact step) of `case`.

    Every step, as LAMMPS dumps it.
    """
    mass = 4.0 * math.pi / 3.0 * RADIUS**3 * DENSITY
    inertia = 0.4 * mass * RADIUS**2
    init = INITIAL[case]
    x, v, w = (np.array(init[k], dtype=float) for k in "xvw")
    law = _Pair(mass) if case == 1 else _Wall(mass)
    f, t = np.zeros_like(x), np.zeros_like(x)  # setup: no contact at step 0
    states = []

    def record():
        ids = np.arange(1, len(x) + 1, dtype=float)[:, None]
        states.append(np.hstack([ids, x, v, w, f, t]))

    record()
    for _ in range(STEPS):
        v += 0.5 * DT * f / mass
        w += 0.5 * DT * t / inertia
        x += DT * v
        f, t = law.forces(x, v, w)
        v += 0.5 * DT * f / mass
        w += 0.5 * DT * t / inertia
        record()
    return np.arange(STEPS + 1), np.array(states), np.array(law.sliding)


def parse_dump(text):
    """(steps, states [step, particle, 16]) from a LAMMPS custom dump sorted by id."""
    steps, states = [], []
    for block in text.split("ITEM: TIMESTEP\n")[1:]:
        lines = block.splitlines()
        count = int(lines[2])
        steps.append(int(lines[0]))
        states.append([[float(value) for value in line.split()] for line in lines[-count:]])
    return np.array(steps), np.array(states)


def run_lammps(case, workdir):
    """Run data/in.two_body for `case` with `lmp` in `workdir`; (steps, states)."""
    dump = Path(workdir) / f"case{case}.dump"
    subprocess.run(["lmp", "-in", str(INPUT), "-var", "case", str(case), "-var", "out", str(dump),
                    "-log", str(Path(workdir) / f"case{case}.log"), "-screen", "none"],
                   check=True, cwd=workdir, timeout=120)
    return parse_dump(dump.read_text())


def read_golden():
    """{case: (steps, states)} from data/lammps_two_body.csv."""
    table = np.loadtxt(GOLDEN, delimiter=",", comments="#")
    out = {}
    for case in (1, 2):
        rows = table[table[:, 0] == case]
        steps = np.unique(rows[:, 1]).astype(int)
        out[case] = (steps, rows[:, 2:].reshape(len(steps), -1, COLUMNS))
    return out


def write_golden(workdir):
    version = subprocess.run(["lmp", "-h"], capture_output=True, text=True).stdout.split("\n")[1].strip()
    lines = [f"# {version}: data/in.two_body, every {GOLDEN_EVERY}th step (made by lammps_two_body.py)",
             "# case,step,id,x,y,z,vx,vy,vz,omegax,omegay,omegaz,fx,fy,fz,tqx,tqy,tqz (SI)"]
    for case in (1, 2):
        steps, states = run_lammps(case, workdir)
        for step, state in zip(steps, states):
            if step % GOLDEN_EVERY == 0:
                lines += [",".join([str(case), str(step)] + [repr(float(value)) for value in row]) for row in state]
    GOLDEN.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    import tempfile

    sys.exit(write_golden(tempfile.mkdtemp()))
