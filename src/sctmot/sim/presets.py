"""Dataset presets of SynthSwarm (``sctmot/configs/sim-<name>.yaml``).

=============  ==========  ==============================  ==================================================
preset         size        layout                          purpose
=============  ==========  ==============================  ==================================================
``mini``       320x192     ``OUT/SEQ`` x 3, 40 frames       tests and smoke runs (about a second)
``synthswarm`` 640x384     ``OUT/{train,val,test}/SEQ``     the benchmark: 24/6/10 sequences of 150-300 frames
                           24/6/10
``paper``      1920x1080   ``OUT/{train,test}/SEQ`` 12/8   AIRMOT-like full-HD video for GPU users
=============  ==========  ==============================  ==================================================

``--sequences`` and ``--frames`` override the per-split counts and lengths. Sequence ``i`` of a
split is drawn from ``SeedSequence([seed, crc32(split), i])``, so a smaller draw is a prefix of the
full one (same frames count aside).

Example:
    >>> p = load_preset("mini")
    >>> p.scene.size, p.layout()
    ((320, 192), {'': 3})
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np

from sctmot.config import CONFIG_DIR, load_config
from sctmot.errors import SctmotError
from sctmot.sim.scene import SceneConfig

PRESETS: tuple[str, ...] = ("mini", "synthswarm", "paper")


@dataclass
class SimPreset:
    """A dataset recipe.

    Attributes:
        name: preset name (used in sequence names).
        splits: sequences per split (``OUT/<split>/SEQ``); empty for a flat ``OUT/SEQ`` layout.
        sequences: sequences of a flat layout.
        scene: per-sequence drawing ranges.
    """

    name: str = "synthswarm"
    splits: dict[str, int] = field(default_factory=lambda: {"train": 24, "val": 6, "test": 10})
    sequences: int = 3
    scene: SceneConfig = field(default_factory=SceneConfig)

    def layout(self, sequences: int | None = None) -> dict[str, int]:
        """``{split: count}`` (split ``""`` for a flat layout), with an optional per-split override."""
        base = dict(self.splits) if self.splits else {"": self.sequences}
        return {k: (sequences if sequences is not None else v) for k, v in base.items()}


def load_preset(name_or_path: str) -> SimPreset:
    """Load a bundled preset by name (``mini``, ``synthswarm``, ``paper``) or a YAML file path."""
    if name_or_path in PRESETS:
        return load_config(SimPreset, CONFIG_DIR / f"sim-{name_or_path}.yaml")
    if name_or_path.endswith((".yaml", ".yml")):
        return load_config(SimPreset, name_or_path)
    raise SctmotError(f"unknown simulator preset {name_or_path!r}; known: {', '.join(PRESETS)} (or a .yaml path)")


def sequence_rng(seed: int, split: str, index: int) -> np.random.Generator:
    """The generator of sequence ``index`` of ``split`` (independent of how many sequences are drawn)."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(split.encode()), int(index)]))


def sequence_name(preset: str, split: str, index: int) -> str:
    """``SynthSwarm-<split or preset>-<NNN>`` (1-based)."""
    return f"SynthSwarm-{split or preset}-{index + 1:03d}"
