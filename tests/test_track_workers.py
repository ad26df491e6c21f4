"""``sctmot track --workers N`` and ``--engine ray``: the files of one worker on the same threads byte for byte, a
failed source reported while the others are tracked (exit 1), bad worker counts refused before any work (exit 2).

The reference is ``--workers 1 --threads 1``: each worker runs torch on one thread, and torch's oneDNN convolutions
round differently on another thread count (the detector's boxes move by ~1e-5 px), which can move a written box by
0.01 px; the files depend on the threads per worker, not on the number of workers or the engine."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from _cli_helpers import run_cli
from sctmot import parallel
from sctmot.errors import SctmotError
from sctmot.io import MotTable, SeqInfo, read_gt, write_det, write_gt, write_seqinfo
from sctmot.io.frames import FrameSource
from sctmot.parallel import SourceJob, WorkerSetup, one_line, track_job
from sctmot.pipeline import PipelineConfig, TrackReport, run_track
from sctmot.sim import simulate_dataset


@pytest.fixture(scope="module")
def batch(tmp_path_factory) -> Path:
    """A root of three 10-frame mini clips (images) and one gt-only sequence tracked on its det/det.txt."""
    root = tmp_path_factory.mktemp("batch")
    clips = simulate_dataset(root, "mini", seed=7, sequences=3, frames=10)
    gt = read_gt(clips[0] / "gt" / "gt.txt")
    seq = root / "GTONLY-1"
    write_seqinfo(SeqInfo("GTONLY-1", 10, 320, 192), seq / "seqinfo.ini")
    write_gt(gt, seq / "gt" / "gt.txt")
    det = MotTable.from_arrays(gt.frame, -np.ones(len(gt)), gt.boxes, np.full(len(gt), 0.9))
    write_det(det, seq / "det" / "det.txt")
    return root


@pytest.fixture(scope="module")
def serial(batch, tmp_path_factory) -> Path:
    """The batch tracked by one worker (in this process) on one thread: the reference files."""
    out = tmp_path_factory.mktemp("serial")
    threads = torch.get_num_threads()
    try:
        assert run_cli(["track", str(batch), "--out", str(out), "--threads", "1"]) == 0
    finally:
        torch.set_num_threads(threads)  # the other tests keep this process's setting
    return out


def _bad_folder(root: Path, clip: Path) -> Path:
    """A copy of the MOT sequence ``clip`` whose 3rd frame is not the size its seqinfo.ini declares: found only
    once that frame is read (a failure mid-source; an image folder's mixed sizes are refused when it opens)."""
    import shutil

    bad = root / "bad"
    shutil.copytree(clip, bad)
    img = cv2.imread(str(bad / "img1" / "000003.jpg"))
    cv2.imwrite(str(bad / "img1" / "000003.jpg"), img[:50, :80])
    return bad


def test_two_workers_write_the_serial_runs_files_byte_for_byte(batch, serial, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "w2"
    assert run_cli(["track", str(batch), "--out", str(out), "--workers", "2"]) == 0
    text = capsys.readouterr().out
    names = sorted(p.name for p in serial.glob("*.txt"))
    assert len(names) == 4 and names == sorted(p.name for p in out.glob("*.txt"))
    for name in names:
        assert (out / name).read_bytes() == (serial / name).read_bytes(), name
    assert any((serial / n).stat().st_size for n in names)  # something was tracked
    assert "tracked 1 sequence(s) on their detections, 10 frames" in text
    assert "tracked 4 source(s), 40 frames" in text and "failed" not in text


def test_a_failing_source_is_reported_and_the_others_are_tracked(batch, serial, tmp_path, capsys):
    clips = sorted(batch.glob("SynthSwarm-*"))
    bad = _bad_folder(tmp_path, clips[0])
    out = tmp_path / "res"
    capsys.readouterr()
    args = ["track", str(clips[0]), str(bad), str(clips[1]), "--out", str(out), "--workers", "2", "--save-video"]
    assert run_cli(args) == 1
    lines = capsys.readouterr().out.splitlines()
    failed = [ln for ln in lines if ln.startswith("bad: failed: ")]
    assert len(failed) == 1 and "000003.jpg" in failed[0] and "differs from the" in failed[0]
    assert lines[-1].endswith("; 1 source(s) failed") and "tracked 2 source(s), 20 frames" in lines[-1]
    for clip in clips[:2]:
        assert (out / f"{clip.name}.txt").read_bytes() == (serial / f"{clip.name}.txt").read_bytes()
        cap = cv2.VideoCapture(str(out / f"{clip.name}.mp4"))  # --save-video, written by the worker
        n = 0
        while cap.read()[0]:
            n += 1
        assert n == 10
    assert (out / "bad.txt").is_file()  # the frames done before the failure, as an interrupted serial run keeps


def test_a_mistake_is_still_found_before_any_work(batch, tmp_path, capsys):
    out = tmp_path / "res"
    assert run_cli(["track", str(batch), str(tmp_path / "missing.mp4"), "--out", str(out), "--workers", "2"]) == 2
    assert "error:" in capsys.readouterr().err and not out.exists()


@pytest.mark.parametrize("n", ["0", "-1", "two"])
def test_workers_below_one_is_an_error(batch, tmp_path, capsys, n):
    assert run_cli(["track", str(batch), "--out", str(tmp_path / "res"), "--workers", n]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "--workers" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(SctmotError, match="--workers"):
        run_track([batch], tmp_path / "res", workers=0)


def test_ray_address_needs_the_ray_engine(batch, tmp_path, capsys):
    assert run_cli(["track", str(batch), "--out", str(tmp_path / "r"), "--ray-address", "auto"]) == 2
    assert "--ray-address needs --engine ray" in capsys.readouterr().err


def test_a_ray_cluster_that_cannot_be_reached_is_one_error_line(batch, tmp_path, monkeypatch, capsys):
    """A ``ray://`` address without ``ray[client]``, or no cluster there: Ray's ValueError was a traceback."""
    ray = pytest.importorskip("ray")

    def refuse(**kwargs):
        raise ConnectionError(f"could not connect to {kwargs.get('address')}\nmore detail")

    monkeypatch.setattr(ray, "init", refuse)
    args = ["track", str(batch), "--out", str(tmp_path / "r"), "--engine", "ray", "--ray-address", "ray://h:1"]
    assert run_cli(args) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error: --engine ray: cannot start Ray at ray://h:1: could not connect" in err


def test_ray_engine_without_ray_is_one_line_naming_the_extra(batch, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails as if not installed
    assert run_cli(["track", str(batch), "--out", str(tmp_path / "r"), "--engine", "ray", "--workers", "2"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "error: --engine ray needs Ray, which is not installed: pip install 'sctmot[ray]'"
    assert not (tmp_path / "r").exists()


def test_a_job_that_raises_is_its_result_not_an_exception(tmp_path, monkeypatch):
    monkeypatch.setattr(parallel, "pin_threads", lambda n: None)  # this process keeps its threads
    monkeypatch.setattr(parallel, "_STATE", {})

    class Broken(FrameSource):
        path = Path("broken")

        def __len__(self) -> int:
            return 3

        def __iter__(self):
            raise RuntimeError("decoder gone")

    setup = WorkerSetup(PipelineConfig(appearance=None), tmp_path, False)
    res = track_job(setup, SourceJob("broken", source=Broken()))
    assert res.summary is None and res.error.startswith("RuntimeError: decoder gone (")
    assert one_line(SctmotError("first\nsecond")) == "first"
    report = TrackReport(tmp_path, failed=[("broken", res.error)])
    assert report.format().splitlines()[0] == f"broken: failed: {res.error}"


def test_ray_engine_tracks_like_the_serial_run(batch, serial, tmp_path, capsys):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    assert run_cli(["track", str(batch), "--out", str(out), "--engine", "ray", "--workers", "2"]) == 0
    assert "tracked 4 source(s), 40 frames" in capsys.readouterr().out
    for p in serial.glob("*.txt"):
        assert (out / p.name).read_bytes() == p.read_bytes(), p.name


def test_one_worker_also_reports_a_failing_source_and_tracks_the_others(batch, serial, tmp_path, capsys):
    """With one worker the first failure ended the run (exit 2) and the sources after it were never tracked."""
    clips = sorted(batch.glob("SynthSwarm-*"))
    bad = _bad_folder(tmp_path, clips[0])
    out = tmp_path / "res1"
    capsys.readouterr()
    assert run_cli(["track", str(bad), str(clips[1]), "--out", str(out)]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert [ln for ln in lines if ln.startswith("bad: failed: ")] and lines[-1].endswith("; 1 source(s) failed")
    assert (out / f"{clips[1].name}.txt").read_bytes() == (serial / f"{clips[1].name}.txt").read_bytes()


def test_the_progress_bar_leaves_out_the_frames_of_a_failed_source(monkeypatch, capsys):
    """It ended at 15/15 though one source stopped after 2 frames (audit 5, O5)."""

    class Frames:
        def __init__(self, n):
            self.n = n

        def __len__(self):
            return self.n

    jobs = [parallel.SourceJob("a", Frames(10)), parallel.SourceJob("b", Frames(5))]
    results = [parallel.SourceResult("a", frames=10), parallel.SourceResult("b", error="frame 3: too small")]

    def pool(jobs_, setup, workers, done):
        for job, res in zip(jobs_, results, strict=True):
            done(job, res)
        return results

    monkeypatch.setattr(parallel, "run_pool", pool)
    assert parallel.track_all(jobs, None, 2) == results
    bar = capsys.readouterr().err.replace("\r", "\n").strip().splitlines()[-1]
    assert "10/10" in bar and "1 failed" in bar, bar
