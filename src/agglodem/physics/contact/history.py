"""Layout of the per-contact history arrays (docs/model.md#tangential-contact).

Each contact (a pair i < j of the neighbour list, or a particle and the wall)
carries one row of floats and one row of ints. The layout is shared by the
force kernels, the neighbour-list merge, agglomerate files and checkpoints.

Float columns (`history_f`, float64, shape (n, N_FLOAT)):
  FT_X, FT_Y, FT_Z   tangential spring force on i, F_t [N] (wall: on the particle)
  U_X, U_Y, U_Z      unit tangent of the Mindlin-Deresiewicz branch, u
  T_STAR             reversal value T* [N] (scalar along u)
  T_2STAR            reversal value T** [N]
  P_PREV             elastic normal force P of the previous step [N] (for Delta P)
  JKR_ROOT           t = sqrt(a/a0) of the last step, the warm start of the JKR inversion

Int columns (`history_i`, int64, shape (n, N_INT)):
  BONDED             1 while the pair is bonded (JKR) or in contact (Hertz)
  PEELED             1 once peeling is complete (post-peeling stage)
  BRANCH             LOAD, UNLOAD or RELOAD (post-peeling only)
  SLIDING            1 if the sliding limit capped F_t in the last step
  BREAKS             number of bond-break events of this pair so far
"""

FT_X, FT_Y, FT_Z, U_X, U_Y, U_Z, T_STAR, T_2STAR, P_PREV, JKR_ROOT = range(10)
N_FLOAT = 10
FLOAT_COLUMNS = ("ft_x", "ft_y", "ft_z", "u_x", "u_y", "u_z", "t_star", "t_2star", "p_prev", "jkr_root")

BONDED, PEELED, BRANCH, SLIDING, BREAKS = range(5)
N_INT = 5
INT_COLUMNS = ("bonded", "peeled", "branch", "sliding", "breaks")

# Mindlin-Deresiewicz branches (docs/model.md#tangential-contact item 2)
LOAD, UNLOAD, RELOAD = 0, 1, 2
