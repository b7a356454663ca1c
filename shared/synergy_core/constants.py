"""Every choice the paper leaves open, in one place.

Kutsuzawa & Hayashibe (2022) leave masses, damping, gears, timestep, start pose and many
optimiser settings unspecified. Where the authors' published code fixes them we follow the
code (the authors' published code); where it does not either, the choice is ours. Each constant says which.
Nothing else in the package hard-codes these numbers.
"""

from __future__ import annotations

import math
from typing import Final

# --- arm geometry (paper §2.2, tables 1 and 4; the authors' published model) -------------------------------------------------------
SHOULDER_POS = (-0.15, 0.0, 0.6)  # code: shoulder joint in the world frame
UPPER_ARM_LENGTH = 0.36  # paper table 4, original arm
FOREARM_LENGTH = 0.27  # paper table 4, original arm
HAND_OFFSET = 0.09  # code: finger frame ahead of the wrist; the hand point is its origin
ARM_LENGTHS = {  # paper table 4: (shoulder-to-elbow, elbow-to-wrist) in m
    "original": (0.36, 0.27),
    "shorter": (0.31, 0.22),
    "longer": (0.41, 0.32),
}
DENSITY = 1000.0  # code: inertias from geoms at water density
# The authors' geometry, geom by geom, as their published model has it. Capsules are (from, to, radius) segments
# in their body's frame; the two link capsules stop short of the next joint by a gap, so
# the shorter and longer arms (table 4) keep the same description.
UPPER_ARM_RADIUS = 0.05  # code
FOREARM_RADIUS = 0.035  # code
UPPER_ARM_CAPSULE_GAP = 0.015  # code: capsule (0,0,0) -> (0,0,-(U - 0.015))
FOREARM_CAPSULE_GAP = 0.045  # code: capsule (0,0,0) -> (F - 0.045, 0, 0)
PALM_BOX_CENTRE = (0.045, 0.0, 0.0)  # code
PALM_HALF_SIZE = (0.045, 0.04, 0.01)  # code
FINGER_OFFSETS_Y = (0.024, -0.008, 0.008, -0.024)  # code: four fingers across the palm
FINGER_SEGMENTS = (  # code: three phalanges per finger, at y = each offset
    ((0.0, 0.0), (0.03, 0.0), 0.008),
    ((0.03, 0.0), (0.06, -0.01), 0.0075),
    ((0.06, -0.01), (0.075, -0.018), 0.007),
)  # ((x, z) from, (x, z) to, radius)
THUMB_POS = (0.03, 0.04, 0.0)  # code: the thumb is a body of its own on the palm
THUMB_SEGMENTS = (  # code
    ((0.0, 0.0, 0.0), (0.02, 0.025, -0.01), 0.009),
    ((0.02, 0.025, -0.01), (0.045, 0.035, -0.018), 0.009),
    ((0.045, 0.035, -0.018), (0.058, 0.035, -0.022), 0.009),
)
# An earlier, simplified copy of the hand (two finger capsules, no thumb, a smaller palm):
# 4.463 kg where the authors' arm weighs 4.529. Kept only as ArmParams(geometry=
# "simplified") so the runs made on it (results/simplified_arm) can still be replayed.
SIMPLIFIED_UPPER_ARM_CAPSULE_GAP = 0.02
SIMPLIFIED_FOREARM_CAPSULE_GAP = 0.044
SIMPLIFIED_PALM_HALF_SIZE = (0.035, 0.025, 0.02)
SIMPLIFIED_FINGER_RADIUS = 0.012
SIMPLIFIED_FINGER_LENGTH = 0.0725
DEFAULT_ARM_GEOMETRY: Final = "authors"
# Every record written before ArmParams had a geometry (policy configs, map fingerprints)
# was made on the simplified hand: a record without the field is read as this one.
UNRECORDED_ARM_GEOMETRY: Final = "simplified"

JOINT_NAMES = (
    "shoulder_abduction",
    "shoulder_flexion",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_abduction",
    "wrist_flexion",
)
JOINT_AXES = ((1, 0, 0), (0, -1, 0), (0, 0, 1), (0, -1, 0), (-1, 0, 0), (0, 0, 1), (0, -1, 0))
JOINT_RANGES = (  # paper table 1 (rad)
    (-1.57, 0.70),
    (-0.85, 1.57),
    (-0.85, 0.85),
    (-1.50, 1.05),
    (-1.50, 1.57),
    (-0.50, 0.50),
    (-1.05, 1.05),
)
ARMATURE = 0.1  # code, every joint
JOINT_DAMPING = (5.0, 5.0, 5.0, 5.0, 5.0, 1.0, 1.0)  # code: shoulder/elbow 5, wrist 1
MOTOR_GEARS = (100.0, 100.0, 100.0, 70.0, 70.0, 30.0, 30.0)  # code: N m at |ctrl| = 1
TIMESTEP = 0.01  # code: one Euler physics step per 10 ms control step
GRAVITY = -9.8  # code
N_JOINTS = 7

# --- task (paper §2.2, eqs 2.4-2.10) ----------------------------------------------------------------
EPISODE_STEPS = 100  # T, t_finish
TARGET_STEP = 50  # t_target
CONTROL_DT = 0.01
K1_VELOCITY = 0.002
K2_EFFORT = 0.2  # with the code's gears and actions in control units (the authors' published code)
TARGET_RADIUS = 0.15  # l
UPPER_RAISE = 0.05  # z
HAND_HOME = (0.21, 0.0, 0.24)  # code: hand at the zero pose; the paper prints x and z swapped
# Code: the k1 term uses the 7 joint velocities; "hand" is the paper's text (option).
DEFAULT_VELOCITY_TERM: Final = "joint"
# Code: the targets run clockwise from -y; "paper" is the text's eqs. 2.4-2.10 (option).
DEFAULT_DIRECTION_CONVENTION: Final = "code"
# Ours: the hand is read at the state after each step. "authors" reproduces mujoco-py's
# reading of xpos straight after mj_step, which lags one step (option).
DEFAULT_HAND_READING: Final = "after_step"

# --- synergies (paper §2.3, eqs 2.11-2.14; the authors' published code) -------------------------------------------------------------
NMF_INIT = "nndsvd"  # code
NMF_SOLVER = "cd"  # code: coordinate descent, Frobenius loss
NMF_MAX_ITER = 1000  # code, for the synergies used by the generalisation
NMF_MAX_ITER_R2 = 10000  # code, for the R^2 curve
# Ours: sklearn's nndsvd init runs a randomized SVD; the code leaves its seed to numpy's
# global state, so W's last bits (~1e-14) depended on what the process did before. Fixed.
NMF_RANDOM_STATE = 0
MAX_SYNERGIES = 8  # code: L_h and L_s range over 0..8

# --- generalisation (paper §2.4, eqs 2.15-2.18; the authors' published code) -------------------------------------------------------
CMA_SIGMA0 = 1e-3  # paper
CMA_GENERATIONS = 500  # paper's figures and the code
CMA_REPEATS = 3  # code: each error-map cell is 3 runs x 8 targets
# Ours: searches a map runs at once, all cores together: big enough to fill the rollout
# threads, small enough that progress and cancel checks come every few seconds and memory
# stays near a hundred MB. A map's results are handed on every chunk of that many searches.
SEARCHES_PER_CHUNK = 256
# pycma needs at least 2 dimensions. For L' = 1 we do as the authors: search in 2-D and
# use the first coordinate only (the second is ignored by the decoder).
CMA_MIN_DIMENSION = 2
# Ours: run the searches with the batched engine (synergy_core.cma_batch), which gives
# pycma 4.6.0's default CMA-ES numbers bit for bit (tests/test_cma_engine.py) at a small
# fraction of pycma's Python cost; "pycma" runs pycma itself (the reference). Populations
# below 6 always run pycma (its default mirrored sampling is not reproduced).
CMA_ENGINE: Final = "batched"


def cma_population_size(n_dims: int) -> int:
    """Paper: 4 + floor(3 ln L')."""
    return 4 + int(math.floor(3 * math.log(max(n_dims, 1))))


# --- PPO (paper §2.3, table 2; the authors' published trainer); the presets themselves live in ppo_presets.py -------------
PPO_HIDDEN = (256, 256)
# Ours: the action space's half-width when the effort term sees the raw sampled action
# ("effort_on": "raw"); wide enough that SB3's clip to the space never binds in practice.
RAW_ACTION_BOUND = 10.0
PPO_LOG_STD_INIT = -0.5  # code
DEFAULT_ACTIVATION: Final = "tanh"  # paper's text; the authors' command ran "relu" (option)
