"""Identity switches listed one by one (`sctmot eval --switches`): kinds, ids, gaps, and TrackEval's IDSW count."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from _eval_helpers import linear_tracks
from sctmot.cli import main
from sctmot.eval import evaluate_tables
from sctmot.eval.switches import IdentitySwitch, summarize_switches
from sctmot.io import MotTable, SeqInfo, write_results


def _switches(gt: MotTable, res: MotTable, name: str = "S1") -> tuple[list[IdentitySwitch], int]:
    info = SeqInfo(name, int(gt.frame.max()), 320, 240)
    found: list[IdentitySwitch] = []
    scores = evaluate_tables({name: (gt, info)}, {name: res}, switches=found)
    return found, scores["sequences"][name]["IDSW"]


def test_a_swap_is_two_jumps_with_the_original_ids() -> None:
    gt = MotTable.from_arrays(*_ids(linear_tracks(2, 10), {1: 7, 2: 9}))
    # tracks 40 and 50 follow UAVs 7 and 9, and exchange them from frame 6 on
    res = MotTable.from_arrays(gt.frame, np.where((gt.ids == 7) ^ (gt.frame >= 6), 40, 50), gt.boxes)
    found, idsw = _switches(gt, res)
    assert idsw == len(found) == 2
    assert {(s.frame, s.gt_id, s.previous_track, s.track, s.track_was_on, s.gap, s.kind) for s in found} == {
        (6, 7, 40, 50, 9, 1, "jump"),
        (6, 9, 50, 40, 7, 1, "jump"),
    }


def test_a_track_lost_and_restarted_is_new_and_counts_the_gap() -> None:
    gt = linear_tracks(1, 12)
    keep = ~np.isin(gt.frame, [6, 7, 8])  # the tracker misses frames 6-8, then starts track 2
    res = MotTable.from_arrays(gt.frame[keep], np.where(gt.frame[keep] > 8, 2, 1), gt.boxes[keep])
    found, idsw = _switches(gt, res)
    assert idsw == 1 and [(s.frame, s.previous_track, s.track, s.kind, s.gap) for s in found] == [(9, 1, 2, "new", 4)]


def test_a_track_that_comes_back_is_a_return() -> None:
    gt = linear_tracks(1, 9)
    ids = np.select([gt.frame <= 3, gt.frame <= 6], [1, 2], 1)  # 1, then 2, then 1 again
    found, idsw = _switches(gt, MotTable.from_arrays(gt.frame, ids, gt.boxes))
    assert idsw == 2 and [s.kind for s in found] == ["new", "return"]
    assert summarize_switches(found) == "2 identity switches: 0 jump, 1 new, 1 return"


@pytest.mark.parametrize("seed", range(6))
def test_the_list_has_as_many_switches_as_trackeval_counts(seed: int) -> None:
    """Noisy boxes, random id swaps, dropped rows, duplicate tracks competing for a UAV (where CLEAR's preference
    for the previous frame's match decides), a frame without gt and one without tracks: TrackEval's IDSW."""
    rng = np.random.default_rng(seed)
    gt = linear_tracks(6, 40, spacing=22.0)  # boxes 20 px apart by 22: noisy boxes cross the IoU threshold
    gt = gt.select(gt.frame != 17)
    boxes = gt.boxes + rng.normal(0, 3.0, gt.boxes.shape)
    ids = gt.ids.copy()
    for f in rng.choice(np.arange(2, 41), 8, replace=False):  # from frame f on, two tracks trade their UAVs
        a, b = rng.choice(np.arange(1, 7), 2, replace=False)
        later = gt.frame >= f
        ids = np.where(later & (ids == a), -1, ids)
        ids = np.where(later & (ids == b), a, ids)
        ids = np.where(ids == -1, b, ids)
    ids = np.where(rng.random(len(ids)) < 0.05, 100 + np.arange(len(ids)), ids)  # one-frame fragments
    dup = rng.random(len(ids)) < 0.4  # a second track on the same UAV, at about the same IoU
    frame = np.concatenate([gt.frame, gt.frame[dup]])
    ids = np.concatenate([ids, 200 + gt.ids[dup]])
    boxes = np.concatenate([boxes, gt.boxes[dup] + rng.normal(0, 3.0, (int(dup.sum()), 4))])
    keep = (rng.random(len(ids)) > 0.1) & np.isin(frame, [16, 18, 23], invert=True)
    found, idsw = _switches(gt, MotTable.from_arrays(frame[keep], ids[keep], boxes[keep]))
    assert idsw > 0 and len(found) == idsw
    assert [s.frame for s in found] == sorted(s.frame for s in found)


def test_eval_writes_the_switches_csv(write_mot_seq, tmp_path: Path, capsys) -> None:
    gt = linear_tracks(2, 10)
    write_mot_seq(gt, name="S1")
    (tmp_path / "res").mkdir()
    write_results(MotTable.from_arrays(gt.frame, np.where(gt.frame >= 6, 3 - gt.ids, gt.ids), gt.boxes),
                  tmp_path / "res" / "S1.txt")  # fmt: skip
    out = tmp_path / "sw.csv"
    main(["eval", "--gt", str(tmp_path / "gt"), "--results", str(tmp_path / "res"), "--switches", str(out)])
    assert "2 identity switches: 2 jump, 0 new, 0 return" in capsys.readouterr().out
    lines = out.read_text().splitlines()
    assert lines[0] == "sequence,frame,gt_id,previous_track,track,kind,track_was_on,gap"
    assert sorted(lines[1:]) == ["S1,6,1,1,2,jump,2,1", "S1,6,2,2,1,jump,1,1"]


def _ids(table: MotTable, mapping: dict[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return table.frame, np.vectorize(mapping.get)(table.ids), table.boxes
