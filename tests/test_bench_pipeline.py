"""``sctmot bench pipeline``: one detector run, every tracker on its output, tuned on training detections."""

from __future__ import annotations

import json

import pytest

from sctmot.cli import main
from sctmot.sim import simulate_dataset

pytest.importorskip("trackers")


def test_bench_pipeline_scores_every_tracker_and_reports_the_pipeline_speed(tmp_path, monkeypatch, capsys):
    from sctmot.tracking import SCTTracker

    monkeypatch.setattr(SCTTracker, "search_space", {"high_thresh": [0.4, 0.6]})
    test = tmp_path / "test"
    train = tmp_path / "train"
    simulate_dataset(test, "mini", seed=1, sequences=1, frames=12)
    simulate_dataset(train, "mini", seed=2, sequences=2, frames=12)
    out = tmp_path / "bench.json"
    main(["bench", "pipeline", "--data", str(test), "--out", str(tmp_path / "run"), "--trackers", "sctmot,rf-bytetrack",
          "--tune-on", str(train), "--tune-seqs", "1", "--json", str(out)])  # fmt: skip
    doc = json.loads(out.read_text())
    labels = [r["tracker"] for r in doc["rows"]]
    assert labels[:2] == ["sctmot", "rf-bytetrack"] and "sctmot (tuned)" in labels
    assert doc["tuned"]["sctmot"]["presets"] == ["detections"] and doc["tuned"]["sctmot"]["sequences"] == 1
    assert doc["frames"] == 12 and 0 < doc["pipeline_to_detector"] <= 1
    assert (tmp_path / "run" / "det").is_dir() and len(list((tmp_path / "run" / "det-tune").iterdir())) == 1
    assert "pipeline (detector + sctmot)" in capsys.readouterr().out
