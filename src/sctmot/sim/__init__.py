"""SynthSwarm: air-to-air swarm video simulator and real-trajectory replay renderer.

Quick start::

    from sctmot.sim import simulate_dataset
    seqs = simulate_dataset("/tmp/mini", preset="mini", seed=0)   # 3 sequences, about a second

See :mod:`sctmot.sim.dynamics` (formations, leaders, coupled followers, sub-swarms),
:mod:`sctmot.sim.camera`, :mod:`sctmot.sim.sprites`, :mod:`sctmot.sim.background`,
:mod:`sctmot.sim.render`, :mod:`sctmot.sim.presets` and :mod:`sctmot.sim.writer`.
"""

from sctmot.sim.presets import PRESETS, SimPreset, load_preset
from sctmot.sim.writer import simulate_dataset

__all__ = ["PRESETS", "SimPreset", "load_preset", "simulate_dataset"]
