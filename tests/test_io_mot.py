"""MOTChallenge I/O: round trips, sequence discovery and every validation error (API and CLI)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _eval_helpers import linear_tracks
from sctmot.errors import InputFileError, SctmotError
from sctmot.io import (
    MotTable,
    SeqInfo,
    discover_sequences,
    read_det,
    read_gt,
    read_results,
    read_seqinfo,
    write_det,
    write_gt,
    write_results,
    write_seqinfo,
)


def _tables_equal(a: MotTable, b: MotTable) -> bool:
    return all(
        np.allclose(getattr(a, c), getattr(b, c)) for c in ("frame", "ids", "boxes", "score", "cls", "vis")
    ) and len(a) == len(b)


def test_gt_round_trip_keeps_every_column(tmp_path: Path) -> None:
    gt = MotTable.from_arrays(
        frame=[2, 1, 1],
        ids=[5, 5, 9],
        boxes=[[-3.5, 4, 10, 12.25], [1, 2, 3, 4], [100, 50, 7, 9]],  # negative x at a border is valid
        score=[1, 0, 1],
        klass=[1, 1, 2],
        vis=[0.5, 1, 0.25],
    )
    write_gt(gt, tmp_path / "gt.txt")
    back = read_gt(tmp_path / "gt.txt")
    assert _tables_equal(back, gt.sorted())
    assert back.frame.tolist() == [1, 1, 2] and back.ids.tolist() == [5, 9, 5]


def test_det_and_results_round_trip(tmp_path: Path) -> None:
    det = MotTable.from_arrays([3, 1], [-1, -1], [[1.25, 2.5, 3.75, 4], [0, 0, 1, 1]], score=[0.125, 0.9])
    write_det(det, tmp_path / "det.txt")
    back = read_det(tmp_path / "det.txt")
    assert back.frame.tolist() == [1, 3] and back.ids.tolist() == [-1, -1]
    assert np.allclose(back.boxes, [[0, 0, 1, 1], [1.25, 2.5, 3.75, 4]]) and np.allclose(back.score, [0.9, 0.125])
    assert (tmp_path / "det.txt").read_text().splitlines()[0] == "1,-1,0,0,1,1,0.9000,-1,-1,-1"

    res = linear_tracks(3, 4)
    write_results(res, tmp_path / "res.txt")
    back = read_results(tmp_path / "res.txt", SeqInfo("S", 4, 320, 240))
    assert np.array_equal(back.ids, res.sorted().ids) and np.allclose(back.boxes, res.sorted().boxes)
    assert len((tmp_path / "res.txt").read_text().splitlines()[0].split(",")) == 10


def test_byte_order_mark_and_crlf_are_accepted(tmp_path: Path) -> None:
    (tmp_path / "gt.txt").write_bytes(b"\xef\xbb\xbf1,1,0,0,5,5,1,1,1\r\n2,1,1,0,5,5,1,1,1\r\n")
    assert read_gt(tmp_path / "gt.txt").frame.tolist() == [1, 2]


def test_detection_files_may_repeat_id_minus_one(tmp_path: Path) -> None:
    (tmp_path / "det.txt").write_text("1,-1,0,0,5,5,0.9\n1,-1,9,9,5,5,0.4\n")
    assert read_det(tmp_path / "det.txt").ids.tolist() == [-1, -1]
    with pytest.raises(InputFileError, match="id must be >= 0"):
        read_results(tmp_path / "det.txt")


@settings(max_examples=40, deadline=None)
@given(
    rows=st.lists(
        st.tuples(
            st.integers(1, 50),
            st.integers(0, 10**6),
            st.floats(-500, 5000, allow_nan=False).map(lambda v: round(v, 2)),
            st.floats(-500, 5000, allow_nan=False).map(lambda v: round(v, 2)),
            st.floats(0.01, 900).map(lambda v: round(v, 2)).filter(lambda v: v > 0),
            st.floats(0.01, 900).map(lambda v: round(v, 2)).filter(lambda v: v > 0),
        ),
        max_size=30,
        unique_by=lambda r: (r[0], r[1]),
    )
)
def test_results_round_trip_property(rows: list[tuple], tmp_path_factory: pytest.TempPathFactory) -> None:
    table = MotTable.from_arrays(
        [r[0] for r in rows], [r[1] for r in rows], np.array([r[2:] for r in rows], dtype=float).reshape(-1, 4)
    )
    path = tmp_path_factory.mktemp("prop") / "r.txt"
    write_results(table, path)
    back = read_results(path, SeqInfo("P", 50, 640, 480))
    want = table.sorted()
    assert np.array_equal(back.frame, want.frame) and np.array_equal(back.ids, want.ids)
    assert np.allclose(back.boxes, want.boxes, atol=1e-9)


def test_empty_files_read_as_empty_tables(tmp_path: Path) -> None:
    write_results(MotTable.empty(), tmp_path / "r.txt")
    assert (tmp_path / "r.txt").read_text() == ""
    assert len(read_results(tmp_path / "r.txt")) == 0


def test_seqinfo_round_trip_and_errors(tmp_path: Path) -> None:
    info = SeqInfo("UAVSwarm-99", 164, 812, 428, frame_rate=30.0)
    write_seqinfo(info, tmp_path / "seqinfo.ini")
    assert read_seqinfo(tmp_path / "seqinfo.ini") == info
    (tmp_path / "bad.ini").write_text("[Sequence]\nname=x\nseqLength=ten\nimWidth=5\nimHeight=5\n")
    with pytest.raises(InputFileError, match=r"bad.ini:3: seqlength='ten' is not a valid int"):
        read_seqinfo(tmp_path / "bad.ini")
    (tmp_path / "nokey.ini").write_text("[Sequence]\nname=x\nimWidth=5\nimHeight=5\n")
    with pytest.raises(InputFileError, match="missing required key seqLength"):
        read_seqinfo(tmp_path / "nokey.ini")


def test_discover_sequences_sorted_and_filtered(write_mot_seq, tmp_path: Path) -> None:
    for name in ("B", "A", "C"):
        write_mot_seq(linear_tracks(1, 3), name=name)
    (tmp_path / "gt" / "not-a-seq").mkdir()
    assert [s.name for s in discover_sequences(tmp_path / "gt")] == ["A", "B", "C"]
    assert [s.name for s in discover_sequences(tmp_path / "gt", ["C", "A"])] == ["C", "A"]
    assert [s.name for s in discover_sequences(tmp_path / "gt" / "B")] == ["B"]
    with pytest.raises(SctmotError, match=r"unknown sequence\(s\) \['Z'\]"):
        discover_sequences(tmp_path / "gt", ["Z"])
    with pytest.raises(SctmotError, match="no MOTChallenge sequence"):
        discover_sequences(tmp_path / "gt" / "not-a-seq")
    (tmp_path / "v.mp4").write_bytes(b"\x00")  # a video where a dataset root goes: it said "no such directory"
    with pytest.raises(SctmotError, match=r"v.mp4: is a file, not a folder of MOT sequences$"):
        discover_sequences(tmp_path / "v.mp4")


def test_uavswarm_gt_reads_with_negative_border_boxes(uavswarm_root: Path) -> None:
    seqs = discover_sequences(uavswarm_root)
    tables = [s.load_gt() for s in seqs]
    assert len(seqs) == 36
    assert sum(len(t) for t in tables) == 49661
    assert sum(s.info.seq_length for s in seqs) == 6844
    assert any((t.boxes[:, :2] < 0).any() for t in tables)


# line 2 of each file is the bad one; (gt text, expected message)
BAD_GT = {
    "field count": ("1,1,0,0,5,5,1,1,1\n2,1,0,0,5\n", "expected 6 to 10 comma-separated fields for a gt file, got 5"),
    "non-numeric": ("1,1,0,0,5,5,1,1,1\n2,1,abc,0,5,5,1,1,1\n", "non-numeric field 'abc'"),
    "frame < 1": ("1,1,0,0,5,5,1,1,1\n0,1,0,0,5,5,1,1,1\n", "frame must be >= 1"),
    "frame > seqLength": ("1,1,0,0,5,5,1,1,1\n4,1,0,0,5,5,1,1,1\n", "frame 4 > seqLength 3"),
    "w <= 0": ("1,1,0,0,5,5,1,1,1\n2,1,0,0,0,5,1,1,1\n", "box width and height must be > 0, got w=0 h=5"),
    "h <= 0": ("1,1,0,0,5,5,1,1,1\n2,1,0,0,5,-2,1,1,1\n", "box width and height must be > 0, got w=5 h=-2"),
    "duplicate id": ("1,1,0,0,5,5,1,1,1\n1,1,9,9,5,5,1,1,1\n", "duplicate id 1 in frame 1 (first seen on line 1)"),
    "NaN": ("1,1,0,0,5,5,1,1,1\n2,1,nan,0,5,5,1,1,1\n", "NaN or infinite value"),
    "infinite": ("1,1,0,0,5,5,1,1,1\n2,1,0,inf,5,5,1,1,1\n", "NaN or infinite value"),
    "non-integer frame": ("1,1,0,0,5,5,1,1,1\n2.5,1,0,0,5,5,1,1,1\n", "frame must be an integer, got 2.5"),
    "non-integer id": ("1,1,0,0,5,5,1,1,1\n2,1.5,0,0,5,5,1,1,1\n", "id must be an integer, got 1.5"),
    "negative id": ("1,1,0,0,5,5,1,1,1\n2,-1,0,0,5,5,1,1,1\n", "id must be >= 0, got -1"),
    "field count change": ("1,1,0,0,5,5,1,1,1\n2,1,0,0,5,5,1,1\n", "expected 9 fields like the lines above, got 8"),
}


@pytest.mark.parametrize("kind", list(BAD_GT))
def test_every_validation_error_names_file_line_and_problem(kind: str, write_mot_seq) -> None:
    text, message = BAD_GT[kind]
    seq = write_mot_seq(name="S1", seq_length=3, gt_text=text)
    info = read_seqinfo(seq / "seqinfo.ini")
    with pytest.raises(InputFileError) as err:
        read_gt(seq / "gt" / "gt.txt", info)
    assert err.value.line == 2
    assert str(err.value) == f"{seq / 'gt' / 'gt.txt'}:2: " + err.value.message
    assert message in err.value.message


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sctmot", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("kind", list(BAD_GT))
def test_cli_eval_on_bad_gt_prints_one_line_and_fails(kind: str, write_mot_seq, tmp_path: Path) -> None:
    text, message = BAD_GT[kind]
    write_mot_seq(name="S1", seq_length=3, gt_text=text)
    (tmp_path / "res").mkdir()
    proc = _run_cli("eval", "--gt", str(tmp_path / "gt"), "--results", str(tmp_path / "res"))
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: ") and f"gt.txt:2: {message}" in lines[0]


def test_cli_eval_on_bad_result_file_names_it(write_mot_seq, tmp_path: Path) -> None:
    write_mot_seq(linear_tracks(2, 3), name="S1")
    (tmp_path / "res").mkdir()
    (tmp_path / "res" / "S1.txt").write_text("1,1,0,0,5,5,1,-1,-1,-1\n9,1,0,0,5,5,1,-1,-1,-1\n")
    proc = _run_cli("eval", "--gt", str(tmp_path / "gt"), "--results", str(tmp_path / "res"))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip() == f"error: {tmp_path / 'res' / 'S1.txt'}:2: frame 9 > seqLength 3 of S1"


@pytest.mark.parametrize(
    "text, kind",
    [
        ("1,-1,10,20,5,6,0.9,-1,-1,-1\n2,-1,11.5,20,5,6,0.8,-1,-1,-1\n", "det"),
        (" 1 , 3 , 10 , 20 , 5 , 6 \n\n1,4,1e1,2E1,5,6\r\n", "gt"),
        ("1,3,10,20,5,6,1,1,0.5\n2,3,10,20,5,6,0,2,1\n", "gt"),
        ("3,1,-10,20,5,6,0.7,-1,-1,-1\n", "results"),
    ],
)
def test_the_bulk_parser_reads_valid_files_as_the_line_parser_does(tmp_path, text, kind):
    from sctmot.io.mot import _parse_checked, _parse_valid, _table

    path = tmp_path / "f.txt"
    path.write_text(text)
    fast = _parse_valid(text, kind, None, False)
    assert fast is not None
    a, b = _table(fast, kind, fast.shape[1]), _parse_checked(path, text, kind, None, False)
    for field in ("frame", "ids", "boxes", "score", "cls", "vis"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


@pytest.mark.parametrize(
    "text",
    ["# header\n1,1,1,1,1,1\n", "1,1,1,1,1,1\n1,1,2,2,2,2\n", "1.5,1,1,1,1,1\n", "1,1,1,1,0,1\n", "1,1,1,1,1,nan\n",
     "1,1_0,1,1,1,1\n", "1,1,1,1,1\n", "1,-2,1,1,1,1\n"],
)  # fmt: skip
def test_the_bulk_parser_leaves_every_doubtful_file_to_the_line_parser(text):
    from sctmot.io.mot import _parse_valid

    assert _parse_valid(text, "gt", None, False) is None


def test_a_file_whose_every_line_ends_in_a_comma_is_read(tmp_path):
    from sctmot.io import read_det

    plain, trailing = tmp_path / "a.txt", tmp_path / "b.txt"
    rows = ["1,-1,115,70,24,13,0.9,-1,-1,-1", "2,-1,167,100,15,10,0.8,-1,-1,-1"]
    plain.write_text("\n".join(rows) + "\n")
    trailing.write_text("\n".join(r + "," for r in rows) + "\n")
    a, b = read_det(plain), read_det(trailing)
    assert len(a) == 2 and (a.boxes == b.boxes).all() and (a.score == b.score).all()
    trailing.write_text(rows[0] + ",\n" + rows[1] + "\n")  # only some lines: not a consistent file
    with pytest.raises(InputFileError, match="b.txt:1: expected 7 to 10 comma-separated fields"):
        read_det(trailing)


def test_a_results_file_that_is_a_symbolic_link_is_replaced_not_written_through(tmp_path):
    """`OUT/v.txt -> ../precious.txt` had its target overwritten by the results (audit 5, DL2)."""
    from sctmot.io.mot import MotTable, ResultsWriter

    precious = tmp_path / "precious.txt"
    precious.write_text("keep me\n")
    (tmp_path / "out").mkdir()
    link = tmp_path / "out" / "v.txt"
    link.symlink_to(precious)
    with ResultsWriter(link) as w:
        w.write(MotTable.from_arrays([1], [1], [[0.5, 1, 10, 10]], score=[0.9]))
    assert precious.read_text() == "keep me\n" and not link.is_symlink() and link.read_text().startswith("1,1,")
