"""TrackEval wrapper: hand-computed scores, class/ignore handling, CLI, and parity with TrackEval itself."""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from _eval_helpers import linear_tracks
from sctmot.cli import main
from sctmot.errors import SctmotError
from sctmot.eval import METRIC_KEYS, MissingResultWarning, evaluate_mot, evaluate_tables
from sctmot.io import MotTable, SeqInfo, discover_sequences, write_results


def _score(write_mot_seq, tmp_path: Path, gt: MotTable, res: MotTable | None, **kw) -> dict:
    write_mot_seq(gt, name="S1", **kw)
    (tmp_path / "res").mkdir(exist_ok=True)
    if res is not None:
        write_results(res, tmp_path / "res" / "S1.txt")
    return evaluate_mot(tmp_path / "gt", tmp_path / "res")


def test_perfect_result_scores_100(write_mot_seq, tmp_path: Path) -> None:
    gt = linear_tracks(3, 12)
    out = _score(write_mot_seq, tmp_path, gt, gt)
    assert set(out) == {"sequences", "combined"} and list(out["sequences"]) == ["S1"]
    for scores in (out["sequences"]["S1"], out["combined"]):
        assert list(scores) == list(METRIC_KEYS)
        assert [scores[k] for k in ("HOTA", "DetA", "AssA", "MOTA", "IDF1")] == [100.0] * 5
        assert [scores[k] for k in ("IDSW", "FP", "FN")] == [0, 0, 0]
        assert all(type(scores[k]) is int for k in ("IDSW", "FP", "FN"))


def test_identity_swap_gives_hand_computed_scores(write_mot_seq, tmp_path: Path) -> None:
    # Two targets over 10 frames; the tracker swaps their ids from frame 6 on.
    gt = linear_tracks(2, 10)
    res = MotTable.from_arrays(gt.frame, np.where(gt.frame >= 6, 3 - gt.ids, gt.ids), gt.boxes)
    s = _score(write_mot_seq, tmp_path, gt, res)["combined"]
    assert s["IDSW"] == 2  # each target switches once
    assert s["FP"] == 0 and s["FN"] == 0
    assert s["MOTA"] == pytest.approx(100 * (1 - 2 / 20))  # 90
    # best id mapping keeps 5 of 10 frames per target: IDTP = 10, IDFP = IDFN = 10
    assert s["IDF1"] == pytest.approx(100 * 2 * 10 / (2 * 10 + 10 + 10))  # 50
    # every TP pair shares 5 frames of its 10-frame gt and 10-frame tracker id: A = 5 / (5 + 5 + 5)
    assert s["DetA"] == pytest.approx(100.0) and s["AssA"] == pytest.approx(100 / 3)
    assert s["HOTA"] == pytest.approx(100 * math.sqrt(1 / 3))


def test_misses_and_false_positives_count_by_hand(write_mot_seq, tmp_path: Path) -> None:
    gt = linear_tracks(2, 10)
    drop = (gt.ids == 1) & np.isin(gt.frame, [2, 3, 4])
    fp = MotTable.from_arrays([1, 7], [9, 9], [[250, 200, 20, 20], [250, 200, 20, 20]])
    res = MotTable.concat([gt.select(~drop), fp])
    s = _score(write_mot_seq, tmp_path, gt, res, size=(320, 240))["combined"]
    assert (s["FN"], s["FP"], s["IDSW"]) == (3, 2, 0)
    assert s["MOTA"] == pytest.approx(100 * (1 - 5 / 20))


def test_missing_result_file_is_empty_with_warning(write_mot_seq, tmp_path: Path) -> None:
    gt = linear_tracks(2, 5)
    with pytest.warns(MissingResultWarning, match="S1.txt: no result file for S1"):
        s = _score(write_mot_seq, tmp_path, gt, None)["combined"]
    assert (s["FN"], s["FP"], s["MOTA"], s["HOTA"]) == (10, 0, 0.0, 0.0)


def test_any_gt_class_is_scored_and_zero_conf_rows_are_ignored(write_mot_seq, tmp_path: Path) -> None:
    gt = linear_tracks(2, 6)
    gt.cls[:] = 0  # e.g. a dataset that labels UAVs class 0: TrackEval alone would reject it
    gt.score[(gt.ids == 2) & (gt.frame == 3)] = 0  # MOTChallenge "ignore" row
    res = gt.select(gt.score != 0)
    s = _score(write_mot_seq, tmp_path, gt, res)["combined"]
    assert (s["HOTA"], s["MOTA"], s["IDF1"], s["FN"], s["FP"]) == (100.0, 100.0, 100.0, 0, 0)


def test_combined_is_detection_weighted_over_sequences() -> None:
    info_a, info_b = SeqInfo("A", 10, 320, 240), SeqInfo("B", 10, 320, 240)
    gt = linear_tracks(2, 10)
    half = gt.select(gt.ids == 1)  # B: the tracker finds only one of two targets
    out = evaluate_tables({"A": (gt, info_a), "B": (gt, info_b)}, {"A": gt, "B": half})
    assert out["sequences"]["A"]["MOTA"] == 100.0 and out["sequences"]["B"]["MOTA"] == pytest.approx(50.0)
    assert out["combined"]["FN"] == 10 and out["combined"]["MOTA"] == pytest.approx(75.0)


def test_in_memory_tables_are_checked() -> None:
    info = SeqInfo("A", 10, 320, 240)
    gt = linear_tracks(2, 10)
    dup = MotTable.concat([gt, gt.select(np.array([0]))])
    with pytest.raises(SctmotError, match="A: TrackEval cannot score it"):
        evaluate_tables({"A": (gt, info)}, {"A": dup})
    relabelled = MotTable.from_arrays(gt.frame, -gt.ids * 10**12, gt.boxes)  # any id values score the same
    assert evaluate_tables({"A": (gt, info)}, {"A": relabelled})["combined"]["IDF1"] == 100.0
    late = MotTable.from_arrays(gt.frame + 5, gt.ids, gt.boxes)
    with pytest.raises(SctmotError, match=r"results for A: frames must lie in 1..10"):
        evaluate_tables({"A": (gt, info)}, {"A": late})
    with pytest.raises(SctmotError, match="no sequence to evaluate"):
        evaluate_tables({}, {})


def test_cli_eval_prints_table_and_writes_json(write_mot_seq, tmp_path: Path, capsys) -> None:
    gt = linear_tracks(2, 8)
    write_mot_seq(gt, name="S1")
    write_mot_seq(gt, name="S2")
    write_results(gt, tmp_path / "res" / "S1.txt")
    write_results(gt, tmp_path / "res" / "S-typo.txt")
    main(["eval", "--gt", str(tmp_path / "gt"), "--results", str(tmp_path / "res"), "--json", str(tmp_path / "s.json")])
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].split() == ["sequence", *METRIC_KEYS]
    assert lines[1].split() == ["S1", "100.00", "100.00", "100.00", "100.00", "100.00", "0", "0", "0"]
    assert lines[2].split() == ["S2", "0.00", "0.00", "0.00", "0.00", "0.00", "0", "0", "16"]
    assert lines[3].split()[0] == "COMBINED" and lines[3].split()[-1] == "16"
    assert "warning:" in err and "S2.txt: no result file" in err
    assert "S-typo.txt: no gt sequence 'S-typo'; not scored" in err
    data = json.loads((tmp_path / "s.json").read_text())
    assert data["combined"]["FN"] == 16 and data["sequences"]["S1"]["IDF1"] == 100.0


def test_cli_eval_missing_results_dir_is_one_line_error(write_mot_seq, tmp_path: Path, capsys) -> None:
    write_mot_seq(linear_tracks(1, 3))
    with pytest.raises(SystemExit) as done:
        main(["eval", "--gt", str(tmp_path / "gt"), "--results", str(tmp_path / "nope")])
    assert done.value.code == 2
    assert capsys.readouterr().err.strip() == f"error: {tmp_path / 'nope'}: no such results directory"


# ----------------------------------------------------------------------------- real UAVSwarm gt
def _gt_as_results(root: Path, out: Path, names: list[str] | None = None) -> list[str]:
    out.mkdir(parents=True, exist_ok=True)
    seqs = discover_sequences(root, names)
    for s in seqs:
        shutil.copy(s.gt_path, out / f"{s.name}.txt")
    return [s.name for s in seqs]


def test_cli_eval_of_uavswarm_gt_scores_100_everywhere(uavswarm_root: Path, tmp_path: Path, capsys) -> None:
    names = _gt_as_results(uavswarm_root, tmp_path / "res")
    main(["eval", "--gt", str(uavswarm_root), "--results", str(tmp_path / "res"), "--json", str(tmp_path / "s.json")])
    assert "COMBINED" in capsys.readouterr().out
    data = json.loads((tmp_path / "s.json").read_text())
    assert sorted(data["sequences"]) == names and len(names) == 36
    for scores in [*data["sequences"].values(), data["combined"]]:
        assert [scores[k] for k in ("HOTA", "DetA", "AssA", "MOTA", "IDF1")] == [100.0] * 5
        assert [scores[k] for k in ("IDSW", "FP", "FN")] == [0, 0, 0]


def _corrupt(gt: MotTable, width: int) -> MotTable:
    """Deterministic imperfect tracker output: misses, shifted boxes, id changes and false positives."""
    keep = (gt.frame + gt.ids) % 7 != 0
    mid = (gt.frame.min() + gt.frame.max()) // 2
    ids = np.where((gt.ids % 3 == 0) & (gt.frame > mid), gt.ids + 1000, gt.ids)
    boxes = gt.boxes + np.array([2.0, -1.0, 1.0, 0.0])
    fp_rows = gt.frame % 5 == 0
    fp_boxes = gt.boxes[fp_rows] + np.array([width / 3, 40.0, 0.0, 0.0])
    return MotTable.concat(
        [
            MotTable.from_arrays(gt.frame[keep], ids[keep], boxes[keep]),
            MotTable.from_arrays(gt.frame[fp_rows], gt.ids[fp_rows] + 5000, fp_boxes),
        ]
    )


def _trackeval_direct(gt_root: Path, trackers_root: Path, names: list[str]) -> dict:
    """TrackEval's own Evaluator on the original gt files (no sctmot code), summarised to our keys."""
    import trackeval

    dataset_cfg = {
        "GT_FOLDER": str(gt_root),
        "TRACKERS_FOLDER": str(trackers_root),
        "TRACKERS_TO_EVAL": ["direct"],
        "SKIP_SPLIT_FOL": True,
        "SEQ_INFO": {n: None for n in names},  # lengths from each seqinfo.ini
        "PRINT_CONFIG": False,
    }
    eval_cfg = {
        "USE_PARALLEL": False,
        "PRINT_RESULTS": False,
        "PRINT_CONFIG": False,
        "TIME_PROGRESS": False,
        "OUTPUT_SUMMARY": False,
        "OUTPUT_DETAILED": False,
        "PLOT_CURVES": False,
        "LOG_ON_ERROR": None,
    }
    quiet = {"PRINT_CONFIG": False}
    metrics = [trackeval.metrics.HOTA(quiet), trackeval.metrics.CLEAR(quiet), trackeval.metrics.Identity(quiet)]
    with contextlib.redirect_stdout(io.StringIO()):
        res, msg = trackeval.Evaluator(eval_cfg).evaluate([trackeval.datasets.MotChallenge2DBox(dataset_cfg)], metrics)
    assert msg["MotChallenge2DBox"]["direct"] == "Success"
    per = res["MotChallenge2DBox"]["direct"]

    def ours(r: dict) -> dict:
        h, c, i = r["pedestrian"]["HOTA"], r["pedestrian"]["CLEAR"], r["pedestrian"]["Identity"]
        return {
            "HOTA": 100 * float(np.mean(h["HOTA"])),
            "DetA": 100 * float(np.mean(h["DetA"])),
            "AssA": 100 * float(np.mean(h["AssA"])),
            "MOTA": 100 * float(c["MOTA"]),
            "IDF1": 100 * float(i["IDF1"]),
            "IDSW": int(c["IDSW"]),
            "FP": int(c["CLR_FP"]),
            "FN": int(c["CLR_FN"]),
        }

    return {"sequences": {n: ours(per[n]) for n in names}, "combined": ours(per["COMBINED_SEQ"])}


PARITY_SEQS = ["UAVSwarm-01", "UAVSwarm-05", "UAVSwarm-13"]


@pytest.mark.parametrize("result_kind", ["gt", "corrupted"])
def test_eval_equals_trackeval_called_directly(uavswarm_root: Path, tmp_path: Path, result_kind: str) -> None:
    res_dir = tmp_path / "trackers" / "direct" / "data"  # TrackEval's own layout, also our RES_DIR
    if result_kind == "gt":
        _gt_as_results(uavswarm_root, res_dir, PARITY_SEQS)
    else:
        for s in discover_sequences(uavswarm_root, PARITY_SEQS):
            write_results(_corrupt(s.load_gt(), s.info.im_width), res_dir / f"{s.name}.txt")
    ours = evaluate_mot(uavswarm_root, res_dir, PARITY_SEQS)
    direct = _trackeval_direct(uavswarm_root, tmp_path / "trackers", PARITY_SEQS)
    assert list(ours["sequences"]) == PARITY_SEQS
    for name in [*PARITY_SEQS, None]:
        a = ours["combined"] if name is None else ours["sequences"][name]
        b = direct["combined"] if name is None else direct["sequences"][name]
        assert a == pytest.approx(b, abs=1e-9), name
    if result_kind == "corrupted":  # the comparison is not vacuous
        c = ours["combined"]
        assert c["IDSW"] > 0 and c["FP"] > 0 and c["FN"] > 0 and 0 < c["HOTA"] < 100
