"""Tracking a sequence on detection files: streamed results, frames kept in step with the detections."""

from __future__ import annotations

import numpy as np
import pytest

from _tracking_helpers import linear_scene
from sctmot.io.mot import SeqInfo, discover_sequences, read_results, write_results, write_seqinfo
from sctmot.tracking import TrackerConfig
from sctmot.tracking.sequence import aligned_images, frame_arrays, track_frames, track_sequences


@pytest.fixture
def seq(tmp_path):
    gt = linear_scene([(40, 40), (120, 60), (200, 100)], [(2, 1), (-1, 1.5), (1, -1)], 30)
    root = tmp_path / "seqs" / "Lin-01"
    write_seqinfo(SeqInfo("Lin-01", 30, 320, 240), root / "seqinfo.ini")
    return discover_sequences(root)[0], gt


def test_results_are_written_as_frames_complete(seq, tmp_path, monkeypatch):
    s, gt = seq
    from sctmot.tracking.tracker import SCTTracker

    real, calls = SCTTracker.update, []

    def update(self, dets, embeddings=None):
        calls.append(1)
        if len(calls) == 12:
            raise KeyboardInterrupt  # killed while tracking frame 12
        return real(self, dets, embeddings)

    monkeypatch.setattr(SCTTracker, "update", update)
    with pytest.raises(KeyboardInterrupt):
        track_sequences([s], {s.name: gt}, TrackerConfig("cv"), tmp_path / "out", progress=False)
    kept = read_results(tmp_path / "out" / "Lin-01.txt")
    assert len(kept) and kept.frame.max() == 11  # every frame done is on disk, nothing of frame 12


def test_streamed_results_equal_the_collected_table(seq, tmp_path):
    s, gt = seq
    cfg = TrackerConfig("cv")
    track_sequences([s], {s.name: gt}, cfg, tmp_path / "out", progress=False)
    from sctmot.tracking.tracker import SCTTracker

    table = track_frames(SCTTracker(cfg, (320, 240)), frame_arrays(gt, 30))
    write_results(table, tmp_path / "collected.txt")
    assert (tmp_path / "out" / "Lin-01.txt").read_text() == (tmp_path / "collected.txt").read_text()


def test_aligned_images_fill_the_frames_a_source_skipped():
    frames = [(1, "a"), (2, "b"), (4, "d"), (6, "f")]  # 3 and 5 skipped as corrupt; 6 is beyond the length
    assert list(aligned_images(frames, 5)) == ["a", "b", None, "d", None]


def test_on_the_fly_embeddings_see_their_own_frame(seq):
    s, gt = seq
    from sctmot.tracking.tracker import SCTTracker

    per_frame = frame_arrays(gt, 30)
    images = [np.full((240, 320, 3), f, np.uint8) for f in range(1, 31)]
    images[4] = None
    seen = []

    def embed(image, dets):
        seen.append(int(image[0, 0, 0]))
        return None

    track_frames(SCTTracker(TrackerConfig("cv"), (320, 240)), per_frame, images=images, embeddings=embed)
    assert seen == [f for f in range(1, 31) if f != 5]
