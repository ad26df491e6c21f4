"""Stage-2 training of the appearance branch: a few steps on a tiny rendered clip, resume, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sctmot.errors import SctmotError
from sctmot.eval.association import chance_top1, crop_sequences, evaluate_top1, validation_clips
from sctmot.io.mot import discover_sequences
from sctmot.models.appearance import AppearanceConfig, load_appearance
from sctmot.sim import simulate_dataset
from sctmot.train.appearance import TrainAppearanceConfig, train_appearance

CFG = TrainAppearanceConfig(
    epochs=2, steps_per_epoch=20, clip=8, clips_per_step=2, warmup_steps=5, val_clips=20, threads=1,
    model={"widths": [8, 16], "dim": 16},
)  # fmt: skip


@pytest.fixture(scope="module")
def seqs(tmp_path_factory):
    root = tmp_path_factory.mktemp("mini")
    simulate_dataset(root, "mini", seed=5, sequences=2, frames=30)
    return discover_sequences(root)


def test_a_few_steps_lower_l_asso_and_rank_own_detections_well_above_chance(seqs, tmp_path):
    out = tmp_path / "app.safetensors"
    summary = train_appearance(seqs, out, CFG, val_seqs=seqs, progress=False, log=None)
    first, last = summary["history"][0], summary["history"][-1]
    assert last["l_asso"] < first["l_asso"]
    model = load_appearance(out)
    banks = crop_sequences(seqs, model.config, 0.08, 0.3, np.random.default_rng(0), progress=False)
    clips = validation_clips(banks, 20, 8, 16, 0)
    top1 = evaluate_top1(model, banks, clips, model.config)["all"]["top1"]
    chance = chance_top1(banks, clips)["all"]["top1"]
    assert chance < 0.35 and top1 > chance + 0.4
    assert load_appearance(out).config == AppearanceConfig(widths=(8, 16), dim=16, window=8)


def test_resume_continues_from_the_checkpoint(seqs, tmp_path):
    out = tmp_path / "app.safetensors"
    one = dataclasses.replace(CFG, epochs=1)
    train_appearance(seqs, out, one, val_seqs=seqs, progress=False, log=None)
    lines: list[str] = []
    summary = train_appearance(seqs, out, CFG, val_seqs=seqs, resume=True, progress=False, log=lines.append)
    assert summary["epochs"] == 2 and any("resumed" in x and "epoch 1" in x for x in lines)


def test_no_sequences_is_one_clear_error(tmp_path):
    with pytest.raises(SctmotError, match="no sequence to crop"):
        train_appearance([], tmp_path / "a.safetensors", CFG, progress=False, log=None)


def test_cli_trains_and_records_its_command(seqs, tmp_path):
    from click.testing import CliRunner

    from sctmot.cli import cli
    from sctmot.io.weights import load_weights

    out = tmp_path / "cli.safetensors"
    root = seqs[0].path.parent
    args = ["train", "appearance", "--data", str(root), "--out", str(out), "--epochs", "1", "--steps-per-epoch", "3",
            "--clip", "6", "--threads", "1", "--model", "widths=[8,16]", "--model", "dim=8"]  # fmt: skip
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0, res.output
    info = load_weights(out, kinds=("appearance",)).info
    assert info["command"].startswith("sctmot train appearance --data") and "--steps-per-epoch 3" in info["command"]


def test_a_sequence_without_a_crop_is_skipped_with_a_warning_and_none_at_all_is_an_error(tmp_path):
    """One clip with no UAV in view (an empty gt.txt) refused the whole eval-appearance / train appearance run."""
    simulate_dataset(tmp_path, "mini", seed=5, sequences=2, frames=2)
    seqs = discover_sequences(tmp_path)
    seqs[1].gt_path.write_text("")
    with pytest.warns(UserWarning, match=f"^{seqs[1].name}: no visible ground-truth box .* to crop, skipped$"):
        banks = crop_sequences(seqs, AppearanceConfig(), 0.0, 0.3, np.random.default_rng(0), progress=False)
    assert [b.name for b in banks] == [seqs[0].name]
    seqs[0].gt_path.write_text("")
    with pytest.raises(SctmotError, match=r"001: no visible ground-truth box .* \(nor in the 1 other sequences\)$"):
        crop_sequences(seqs, AppearanceConfig(), 0.0, 0.3, np.random.default_rng(0), progress=False)
