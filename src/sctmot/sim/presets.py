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

import dataclasses
import re
import zlib
from dataclasses import dataclass, field

import numpy as np

from sctmot.config import CONFIG_DIR, check_pairs, check_ranges, load_config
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

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", self.name) or ".." in self.name:
            raise SctmotError(f"simulator preset: name = {self.name!r} must be letters, digits, '_', '-' or '.' "
                              "(it names the sequences' folders)")  # fmt: skip
        counted = {k: v for k, v in self.splits.items() if is_count(v, MAX_SEQUENCES)}
        bad = {k: v for k, v in self.splits.items() if k not in counted or not re.fullmatch(r"[A-Za-z0-9_-]+", str(k))}
        if bad or not is_count(self.sequences, MAX_SEQUENCES):
            raise SctmotError(f"simulator preset: splits {bad or self.splits} / sequences {self.sequences}: every "
                              f"split needs a plain name and 1 to {MAX_SEQUENCES} sequences")  # fmt: skip
        for part, ranges in _SCENE_RANGES.items():
            cfg = self.scene if not part else getattr(self.scene, part)
            where = f"simulator preset: scene{'.' + part if part else ''}"
            check_ranges(cfg, where, ranges)
            check_pairs(cfg, where, [n for n in ranges if n in _PAIRS])
            empty = [f.name for f in dataclasses.fields(cfg) if getattr(cfg, f.name) == ()]
            if empty:
                raise SctmotError(f"{where}: {empty[0]} must list at least one value")

    def layout(self, sequences: int | None = None) -> dict[str, int]:
        """``{split: count}`` (split ``""`` for a flat layout), with an optional per-split override."""
        base = dict(self.splits) if self.splits else {"": self.sequences}
        return {k: (sequences if sequences is not None else v) for k, v in base.items()}


#: The most frames per sequence and sequences per split a preset (or ``--frames``/``--sequences``) may ask for: a
#: dataset beyond them would not fit on a disk, and the request is a typo.
MAX_FRAMES = 100_000
MAX_SEQUENCES = 10_000


def is_count(v: object, most: int) -> bool:
    """Whether ``v`` is a whole number (not a bool) from 1 to ``most``."""
    return isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= most


#: Intervals of the scene's numeric fields by part ("": the scene, then its dynamics, camera, background); every
#: other float must be finite and every other int >= 0 (:func:`sctmot.config.check_ranges`).
_SCENE_RANGES: dict[str, dict[str, str]] = {
    "": {"size": "[16, 8192]", "frames": f"[1, {MAX_FRAMES}]", "fps": "(0, 1000]", "sprite_px": "(0, 4096)",
         "sprite_clip": "(0, 4096)", "mixed_types_prob": "[0, 1]", "spacing_spans": "(0, inf)",
         "fixedwing_speedup": "(0, inf)", "birds": "[0, 1000]", "specks": "[0, 10000]", "exposure": "[0, 1]",
         "noise_sigma": "[0, 255]", "jpeg_quality": "[1, 100]", "min_visibility": "[0, 1]"},
    "dynamics": {"n_uav": "[1, 10000]", "n_frames": f"[1, {MAX_FRAMES}]", "fps": "(0, 1000]", "substeps": "[1, 100]",
                 "groups": "[1, 1000]", "split_prob": "[0, 1]", "merge_prob": "[0, 1]", "enter_prob": "[0, 1]",
                 "spacing": "(0, inf)", "range_m": "(0, inf)", "speed": "[0, inf)", "transition_every": "(0, inf)",
                 "elevation": "(-1.6, 1.6)"},
    "camera": {"hfov_deg": "(0, 180)", "shake": "[0, inf)", "track_lag": "[0, inf)", "pan_rate": "[0, inf)",
               "zoom": "(0, inf)"},
    "background": {"ground_prob": "[0, 1]", "cloud_cover": "[0, 1]", "fg_cloud_prob": "[0, 1]",
                   "fg_cloud_cover": "[0, 1]", "glare_prob": "[0, 1]", "building_prob": "[0, 1]"},
}  # fmt: skip
#: The fields above that are inclusive (low, high) ranges.
_PAIRS = {"frames", "sprite_px", "sprite_clip", "spacing_spans", "birds", "specks", "exposure", "noise_sigma",
          "jpeg_quality", "n_uav", "groups", "spacing", "range_m", "speed", "transition_every", "elevation", "shake",
          "track_lag", "pan_rate", "zoom", "cloud_cover", "fg_cloud_cover"}  # fmt: skip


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
