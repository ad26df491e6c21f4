from __future__ import annotations

import pytest

from sctmot.errors import SctmotError
from sctmot.io.weights import BUNDLED_DIR, resolve_weights
from sctmot.motion.learned import LearnedPredictor
from sctmot.tracking import build_track_predictor


def test_resolve_weights_path_then_bundled_name(tmp_path):
    own = tmp_path / "smtp.safetensors"
    own.write_bytes(b"x")
    assert resolve_weights(own) == own  # an existing path wins over the bundled file of that name
    assert resolve_weights("smtp") == BUNDLED_DIR / "smtp.safetensors"
    assert resolve_weights("smtp-T12.safetensors") == BUNDLED_DIR / "smtp-T12.safetensors"
    with pytest.raises(SctmotError, match="nope: no such weights file"):
        resolve_weights("nope")


def test_learned_predictors_load_bundled_files_by_name():
    assert LearnedPredictor.from_weights("smtp-T12").history == 12
    assert build_track_predictor("smtp", "smtp-T12").history == 12
    assert build_track_predictor("eqmotion").kind == "eqmotion"
