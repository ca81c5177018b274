"""The rows of the steppers' scratch array ``W`` (``WORK_ROWS`` × 3 float64, allocated once
per ``run_steps`` call and passed down: no allocation per step) and of ``WM`` (3, M, 3).

Each block below is owned by the one function named with it, which writes it before it
reads it; blocks of functions that are live at the same time (a caller and its callees)
never overlap (``tests/sim/physics/test_scratch.py``). A block is a rotation matrix
(3 rows) and/or single vectors (1 row each).
"""

from __future__ import annotations

# kernels.compute_forces (module loop) and the fused steppers.* passes: R_IB, ω_B, ω_I
FORCES_R, FORCES_W_B, FORCES_W_I = 0, 3, 4
# kernels.compute_forces / steppers._contact_forces_first (target): R_IT, ω_B, ω_I, the
# target position in I, zero wheel momentum
TARGET_R, TARGET_W_B, TARGET_W_I, TARGET_P, TARGET_H0 = 5, 8, 9, 10, 11
# kernels.contact_points: box-query bounds (lo, hi) and a force accumulator
CONTACT_F, CONTACT_LO, CONTACT_HI = 12, 13, 14
# kernels.contact_points (module corners): R_IB, ω_B, ω_I
CMOD_R, CMOD_W_B, CMOD_W_I = 15, 18, 19
# kernels.contact_implicit (target): R_IT, ω_B, ω_I, target impulse, its torque, zero h
IMP_R, IMP_W_B, IMP_W_I, IMP_J, IMP_TAU_J, IMP_H0 = 20, 23, 24, 27, 28, 29
# kernels.contact_implicit (module corners): R_IB, ω_B, ω_I
IMPM_R, IMPM_W_B, IMPM_W_I = 30, 33, 34
# kernels.tree_solve: R_IB, ω_B, ω_I
TREE_R, TREE_W_B, TREE_W_I = 35, 38, 39
# steppers._advance_bodies: R, ω_B, ω_I, zero wheel momentum (target)
ADV_R, ADV_W_B, ADV_W_I, ADV_H0 = 40, 43, 44, 45
# kernels.grip_bonds: R_IB, ω_B, ω_I
GRIP_R, GRIP_W_B, GRIP_W_I = 46, 49, 50
# kernels.module_features_T: R_TB, box centre in T, half extents
FEAT_R_TB, FEAT_C_T, FEAT_HALF = 52, 55, 56
WORK_ROWS = 57

# rows of WM (3, M, 3): module attachment points in I, their velocities, the lever R a_B
WM_ATTACH, WM_ATTACH_V, WM_LEVER = 0, 1, 2
