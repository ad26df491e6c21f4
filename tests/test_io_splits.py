"""``sctmot.io.splits``: the sequences with frames, for the verbs that run on them."""

from __future__ import annotations

import shutil

import pytest

from sctmot.errors import SctmotError
from sctmot.io.mot import discover_sequences
from sctmot.io.splits import with_images
from sctmot.sim import simulate_dataset


def test_a_sequence_without_frames_is_skipped_with_a_warning_or_refused_where_every_one_runs(tmp_path):
    """A gt-only sequence beside one with frames was dropped without a word (eval-detector, eval-appearance, train
    appearance), and bench pipeline / paper failed on it after detecting the others, naming an output file."""
    simulate_dataset(tmp_path, "mini", seed=1, sequences=2, frames=1)
    seqs = discover_sequences(tmp_path)
    shutil.rmtree(seqs[1].img_dir)
    with pytest.warns(UserWarning, match=rf"^{seqs[1].name}: no frames in img1/ \(gt only\), skipped$"):
        assert with_images(seqs) == seqs[:1]
    with pytest.raises(SctmotError, match=rf"^{seqs[1].path}: no frames in img1/ \(gt only\); the detector runs"):
        with_images(seqs, every=True)
    shutil.rmtree(seqs[0].img_dir)
    with pytest.raises(SctmotError, match="none of the sequences has images"):
        with_images(seqs, every=True)
