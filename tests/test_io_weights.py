from __future__ import annotations

import pytest

from sctmot.errors import SctmotError
from sctmot.io.weights import BUNDLED_DIR, resolve_weights
from sctmot.motion.learned import LearnedPredictor
from sctmot.tracking import shared_predictor


def test_resolve_weights_path_then_bundled_name(tmp_path):
    own = tmp_path / "smtp.safetensors"
    own.write_bytes(b"x")
    assert resolve_weights(own) == own  # an existing path wins over the bundled file of that name
    assert resolve_weights("smtp") == BUNDLED_DIR / "smtp.safetensors"
    assert resolve_weights("smtp-T12.safetensors") == BUNDLED_DIR / "smtp-T12.safetensors"
    with pytest.raises(SctmotError, match="nope: no such weights file"):
        resolve_weights("nope")
    missing = tmp_path / "other" / "smtp.safetensors"  # a missing path never falls back to the bundled smtp
    with pytest.raises(SctmotError, match="other/smtp.safetensors: no such weights file$"):
        resolve_weights(missing)


def test_learned_predictors_load_bundled_files_by_name():
    assert LearnedPredictor.from_weights("smtp-T12").history == 12
    assert LearnedPredictor.from_weights("smtp-T16").history == 16
    assert shared_predictor("smtp", "smtp-T12").history == 12
    assert shared_predictor("eqmotion").kind == "eqmotion"


def test_forecast_cli_takes_a_bundled_weights_name(tmp_path):
    import json

    from _motion_helpers import write_swarm_root
    from sctmot.cli import main

    root = write_swarm_root(tmp_path / "gt", n_seqs=1, n_frames=40)
    out = tmp_path / "f.json"
    main(["forecast", "--gt", str(root), "--predictors", "cv", "--history", "12", "--weights", "t12=smtp-T12",
          "--json", str(out)])  # fmt: skip
    data = json.loads(out.read_text())["predictors"]
    assert data["t12"]["windows"] == data["cv"]["windows"] > 0
