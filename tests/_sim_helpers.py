"""Helpers for the simulator tests: small deterministic scenes without clutter or noise."""

from __future__ import annotations

import numpy as np

from sctmot.sim.background import BackgroundConfig
from sctmot.sim.dynamics import DynamicsConfig
from sctmot.sim.scene import Scene, SceneConfig, make_scene


def clean_config(**dyn) -> SceneConfig:
    """A mini-sized scene config with no distractors, no noise and no foreground clouds."""
    return SceneConfig(
        size=(320, 192),
        frames=(30, 30),
        sprite_px=(10.0, 24.0),
        birds=(0, 0),
        specks=(0, 0),
        noise_sigma=(0.0, 0.0),
        mixed_types_prob=0.0,
        background=BackgroundConfig(fg_cloud_prob=0.0),
        dynamics=DynamicsConfig(n_uav=dyn.pop("n_uav", (4, 8)), **dyn),
    )


def black_scene(seed: int, index: int = 0, **dyn) -> Scene:
    """A clean scene whose UAVs are pure black, so ``1 - frame / background`` is the sprite alpha."""
    scene = make_scene(clean_config(**dyn), np.random.default_rng(seed), index=index)
    for model in scene.models:
        for part in model.parts:
            part.colour = np.zeros(3, np.float32)
        model.compile()
    return scene
