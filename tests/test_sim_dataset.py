"""SynthSwarm datasets: determinism, MOTChallenge layout, preset ranges, CLI, replay, eval at 100."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sctmot.cli import main
from sctmot.io import MotTable, SeqInfo, discover_sequences, write_gt, write_results, write_seqinfo
from sctmot.sim import load_preset, simulate_dataset
from sctmot.sim.replay import ReplayConfig, prepare, render_replay_frame, replay_dataset, track_motion


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@pytest.fixture(scope="module")
def mini(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mini")
    simulate_dataset(out, "mini", seed=3)
    return out


def test_same_seed_gives_identical_files(mini: Path, tmp_path: Path) -> None:
    again = tmp_path / "again"
    simulate_dataset(again, "mini", seed=3)
    assert _digest(again) == _digest(mini)
    other = tmp_path / "other"
    simulate_dataset(other, "mini", seed=4, sequences=1)
    name = "SynthSwarm-mini-001/gt/gt.txt"
    assert (other / name).read_bytes() != (mini / name).read_bytes()


def test_fewer_sequences_is_a_prefix_of_the_full_draw(mini: Path, tmp_path: Path) -> None:
    simulate_dataset(tmp_path, "mini", seed=3, sequences=1)
    name = "SynthSwarm-mini-001"
    assert _digest(tmp_path / name) == _digest(mini / name)


def test_mot_layout_and_gt_fields(mini: Path) -> None:
    cfg = load_preset("mini")
    seqs = discover_sequences(mini)
    assert [s.name for s in seqs] == [f"SynthSwarm-mini-00{i}" for i in (1, 2, 3)]
    for s in seqs:
        assert (s.info.im_width, s.info.im_height) == cfg.scene.size
        assert s.info.seq_length == 40 and len(list(s.img_dir.glob("*.jpg"))) == 40
        assert s.image_path(1).is_file() and s.image_path(40).is_file()
        gt = s.load_gt()
        assert len(gt) > 0
        assert set(gt.cls.tolist()) == {1} and set(gt.score.tolist()) == {1.0}
        assert gt.vis.min() >= cfg.scene.min_visibility and gt.vis.max() <= 1.0
        meta = json.loads((s.path / "synthswarm.json").read_text())
        assert meta["preset"] == "mini" and meta["camera"] in ("static", "track", "pan", "zoom")
        assert set(np.unique(gt.ids).astype(str)) <= set(meta["types"])
        assert meta["groups"][0][0] == 1 and meta["formations"][0][0] == 1
        # boxes are inside the image (clipped to visible pixels)
        assert gt.boxes[:, :2].min() >= 0
        assert (gt.xyxy[:, 2] <= s.info.im_width).all() and (gt.xyxy[:, 3] <= s.info.im_height).all()


def test_sizes_and_counts_follow_the_preset(mini: Path) -> None:
    cfg = load_preset("mini").scene
    lo, hi = cfg.sprite_clip
    n_lo, n_hi = cfg.dynamics.n_uav
    for s in discover_sequences(mini):
        gt = s.load_gt()
        assert n_lo <= len(np.unique(gt.ids)) <= n_hi
        assert gt.ids.min() >= 1 and gt.ids.max() <= n_hi
        W, H = s.info.im_width, s.info.im_height
        inner = (gt.boxes[:, 0] > 0) & (gt.boxes[:, 1] > 0) & (gt.xyxy[:, 2] < W) & (gt.xyxy[:, 3] < H)
        inner &= gt.vis >= 0.999  # whole, unoccluded sprites
        side = gt.boxes[inner, 2:].max(1)
        assert len(side) > 0
        assert side.max() <= hi * 1.1 + 6  # span clip plus motion blur
        assert side.min() >= 0.5 * lo  # a sprite seen edge-on is narrower than its span


def test_synthswarm_preset_layout(tmp_path: Path) -> None:
    p = load_preset("synthswarm")
    assert p.layout() == {"train": 24, "val": 6, "test": 10}
    assert p.scene.size == (640, 384) and p.scene.frames == (150, 300)
    assert p.scene.dynamics.n_uav == (2, 40)
    assert load_preset("paper").scene.size == (1920, 1080)
    out = simulate_dataset(tmp_path, "synthswarm", seed=0, sequences=1, frames=2)
    assert [q.relative_to(tmp_path).as_posix() for q in out] == [
        "train/SynthSwarm-train-001",
        "val/SynthSwarm-val-001",
        "test/SynthSwarm-test-001",
    ]


def test_cli_simulate_with_preview(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    main(
        [
            "simulate",
            "--out",
            str(tmp_path),
            "--preset",
            "mini",
            "--sequences",
            "1",
            "--frames",
            "3",
            "--size",
            "160x96",
            "--preview",
        ]
    )
    assert "wrote 1 sequence(s)" in capsys.readouterr().out
    seq = discover_sequences(tmp_path)[0]
    assert (seq.info.im_width, seq.info.im_height, seq.info.seq_length) == (160, 96, 3)
    assert (tmp_path / "preview.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "args,msg",
    [
        (["--preset", "nope"], "unknown simulator preset"),
        (["--size", "64"], "expected WIDTHxHEIGHT"),
        (["--replay", "/nonexistent/gt"], "no such directory"),
    ],
)
def test_cli_simulate_user_errors_are_one_line(tmp_path: Path, args: list[str], msg: str) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "sctmot", "simulate", "--out", str(tmp_path / "o"), *args],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert msg in r.stderr and "Traceback" not in r.stderr


def _write_small_gt(root: Path) -> Path:
    seq = root / "S1"
    frames = np.repeat(np.arange(1, 9), 2)
    ids = np.tile([1, 2], 8)
    boxes = np.array([[10 + 2 * f + 30 * i, 12 + f, 14, 9] for f, i in zip(frames, ids - 1, strict=True)])
    write_gt(MotTable.from_arrays(frames, ids, boxes, vis=np.tile([1.0, 0.5], 8)), seq / "gt" / "gt.txt")
    write_seqinfo(SeqInfo("S1", 9, 96, 64), seq / "seqinfo.ini")
    return seq


def test_replay_reproduces_a_small_gt_exactly(tmp_path: Path) -> None:
    seq = _write_small_gt(tmp_path / "in")
    (out,) = replay_dataset(tmp_path / "in", tmp_path / "out", seed=1)
    assert (out / "gt" / "gt.txt").read_bytes() == (seq / "gt" / "gt.txt").read_bytes()
    s = discover_sequences(out)[0]
    assert (s.info.seq_length, s.info.im_width, s.info.im_height) == (9, 96, 64)
    assert len(list(s.img_dir.glob("*.jpg"))) == 9


def test_replay_draws_each_sprite_inside_its_box(tmp_path: Path) -> None:
    seq = discover_sequences(_write_small_gt(tmp_path / "in"))[0]
    rs = prepare(seq, ReplayConfig(birds=(0, 0), specks=(0, 0)), np.random.default_rng(0))
    img = render_replay_frame(rs, 4).astype(int)
    bg = render_replay_frame(replace(rs, gt=rs.gt.select(rs.gt.frame != 4)), 4).astype(int)  # no UAV in frame 4
    changed = np.abs(img - bg).max(2) > 0
    inside = np.zeros_like(changed)
    for x, y, w, h in rs.gt.at_frame(4).boxes.astype(int).tolist():
        inside[y : y + h, x : x + w] = True
        box = changed[y : y + h, x : x + w]
        # the sprite reaches all four edges of its box
        assert box[0].any() and box[-1].any() and box[:, 0].any() and box[:, -1].any()
    assert not (changed & ~inside).any()


def test_replay_reproduces_real_uavswarm_gt(uavswarm_root: Path, tmp_path: Path) -> None:
    src = uavswarm_root / "UAVSwarm-09"  # 68 frames, 446x270
    (out,) = replay_dataset(src, tmp_path, seed=0)
    assert (out / "gt" / "gt.txt").read_bytes() == (src / "gt" / "gt.txt").read_bytes()
    a, b = discover_sequences(src)[0].info, discover_sequences(out)[0].info
    assert (a.seq_length, a.im_width, a.im_height) == (b.seq_length, b.im_width, b.im_height)
    assert len(list((out / "img1").glob("*.jpg"))) == a.seq_length


def test_eval_scores_the_simulators_own_gt_as_100(mini: Path, tmp_path: Path) -> None:
    from sctmot.eval.mot_metrics import evaluate_mot

    res = tmp_path / "res"
    for s in discover_sequences(mini):
        write_results(s.load_gt(), res / f"{s.name}.txt")
    scores = evaluate_mot(mini, res)["combined"]
    for key in ("HOTA", "DetA", "AssA", "MOTA", "IDF1"):
        assert scores[key] == pytest.approx(100.0), key
    assert scores["IDSW"] == 0 and scores["FP"] == 0 and scores["FN"] == 0


def test_replay_posture_follows_track_acceleration() -> None:
    # a box accelerating to the right, annotated in 3-frame steps (held boxes, as in real gt)
    f = np.arange(1, 41)
    x = 10 + 0.05 * ((f - 1) // 3 * 3) ** 2
    table = MotTable.from_arrays(
        f, np.ones(40), np.stack([x, np.full(40, 20.0), np.full(40, 12.0), np.full(40, 10.0)], axis=1)
    )
    vel, acc = track_motion(table, 1, 40, 30.0, smooth=7)
    assert (vel[8:-8, 0] > 0).all()  # smoothing removes the zero-velocity steps of held boxes
    assert (acc[8:-8, 0] > 0).all() and np.abs(acc[8:-8, 1]).max() < 1e-6


def test_the_command_lines_frame_and_sequence_limits_are_the_simulators():
    from sctmot.cli.bench_simulator_cmd import bench_simulator
    from sctmot.cli.demo_cmd import demo
    from sctmot.cli.simulate_cmd import simulate
    from sctmot.sim.presets import MAX_FRAMES, MAX_SEQUENCES

    def most(cmd, name):
        return next(p for p in cmd.params if p.name == name).type.max

    assert most(simulate, "frames") == most(demo, "frames") == MAX_FRAMES
    assert most(simulate, "sequences") == most(bench_simulator, "sequences") == MAX_SEQUENCES


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"frames": 10**17}, "^frames 100000000000000000: "),
        ({"frames": 2.5}, "^frames 2.5: "),
        ({"sequences": 10**14}, "^sequences "),
        ({"sequences": True}, "^sequences "),
        ({"seed": -1}, "seed"),
        ({"seed": "a"}, "seed"),
        ({"size": "64x64"}, "size"),
        ({"size": (1, 1)}, "size"),
        ({"size": (33.5, 40)}, "size"),
    ],
)
def test_simulate_dataset_checks_its_arguments_as_the_command_line_does(kwargs, message, tmp_path):
    from sctmot.errors import SctmotError
    from sctmot.sim import simulate_dataset

    with pytest.raises(SctmotError, match=message):
        simulate_dataset(tmp_path / "d", **{"frames": 2, "sequences": 1, **kwargs})
    assert not (tmp_path / "d").exists()
    (tmp_path / "afile").write_text("x")
    with pytest.raises(SctmotError, match="^out .*afile: exists and is not a folder"):  # Python names no CLI flag
        simulate_dataset(tmp_path / "afile", frames=2, sequences=1)
