"""The rigid model (Pinocchio, tree + projection) against the hand-written Newton-Euler of
the same multibody."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from stewart_apc.dynamics.rigid import RigidModel
from stewart_apc.model.platform_files import load_platform
from tests.data import PLATFORMS as SPECS
from tests.newton_euler import newton_euler_leg_forces

PLATFORMS = {name: load_platform(name) for name in SPECS}
MODELS = {name: RigidModel(p) for name, p in PLATFORMS.items()}


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), name=st.sampled_from(sorted(PLATFORMS)))
def test_rigid_model_matches_newton_euler_on_random_states(seed, name):
    platform = PLATFORMS[name]
    rng = np.random.default_rng(seed)
    pose = platform.home + rng.uniform(-1, 1, 6) * [0.03, 0.03, 0.03, 0.08, 0.08, 0.08]
    twist = rng.normal(size=6) * [0.2, 0.2, 0.2, 0.5, 0.5, 0.5]
    accel = rng.normal(size=6) * [2.0, 2.0, 2.0, 5.0, 5.0, 5.0]
    wrench = rng.normal(size=6) * [300.0, 300.0, 300.0, 30.0, 30.0, 30.0]
    preload = rng.uniform(-2000.0, 2000.0, platform.n_redundant)
    rigid = MODELS[name].affine(pose, twist, accel, wrench).leg_forces(preload)[0]
    oracle = newton_euler_leg_forces(platform, pose, twist, accel, wrench, preload)
    assert np.abs(rigid - oracle).max() <= 1e-9 * np.abs(oracle).max()
