"""The integer codes of a contact model's slots and options, as the kernels receive them.

One code per named choice; `model.ContactModel` maps the names to these codes
(`ContactFlags`), the kernels in compose.py branch on them. A slot's branch is
the same for every contact of a run.
"""

# normal law
NORMAL_JKR = 0  #: JKR after Thornton & Yin, with hysteresis; Hertz where the contact has no adhesion
NORMAL_HERTZ = 1  #: Hertz: no adhesion whatever the surface energy (the model refuses gamma > 0)

# tangential law
TANGENTIAL_THORNTON_YIN = 0  #: Savkoor-Briggs peeling, then Mindlin-Deresiewicz (Thornton & Yin 1991)
TANGENTIAL_MINDLIN_DERESIEWICZ = 1  #: Mindlin-Deresiewicz from the first touch (no peeling stage)
TANGENTIAL_LINEAR = 2  #: LAMMPS `tangential mindlin`: a linear spring 8 G* a on the slip, Coulomb cap

# damping law
DAMPING_RESTITUTION = 0  #: 2 beta sqrt(m* k), beta from the restitution (paper Eqs. 9-10)
DAMPING_TSUJI = 1  #: LAMMPS `damping tsuji`: alpha(e) sqrt(m* k), Tsuji's polynomial alpha(e)

# options
PULL_OFF_EFFECTIVE, PULL_OFF_PARTICLE = 0, 1
BREAK_TEAR_OFF, BREAK_MAX_TENSION = 0, 1
DAMPING_STIFFNESS_JKR, DAMPING_STIFFNESS_HERTZ = 0, 1
TORQUE_ARM_CONTACT, TORQUE_ARM_RADIUS = 0, 1
#: LAMMPS's arms: R in the contact velocity, R - alpha/2 in pair torques, R in wall torques
TORQUE_ARM_LAMMPS = 2
