"""``sctmot bench simulator``: figures come out positive and consistent, JSON is written."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sctmot.bench.simulator import bench_simulator
from sctmot.cli import main


def test_bench_counts_frames_and_stages() -> None:
    r = bench_simulator(size=(160, 96), frames=4, sequences=2, n_uav=3)
    assert r["frames"] == 8 and r["mean_uavs"] == 3.0
    assert r["render_fps_per_core"] >= r["fps_per_core"] >= r["fps_with_scene_setup_per_core"] > 0
    ms = r["ms_per_frame"]
    assert 1000.0 / r["fps_per_core"] == pytest.approx(ms["render"] + ms["jpeg"], rel=1e-6)


def test_cli_bench_simulator_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "b.json"
    main(["bench", "simulator", "--size", "160x96", "--frames", "3", "--sequences", "1", "--json", str(out)])
    text = capsys.readouterr().out
    assert "frames/s per core" in text
    data = json.loads(out.read_text())
    assert data["size"] == "160x96" and data["frames"] == 3
