"""Nothing lost on a kill: every trainer killed mid-run and resumed from ``<out>.ckpt`` writes the uninterrupted
run's weights bit for bit (CPU, one thread); a bad checkpoint or an unwritable ``--out`` is one ``error:`` line.

A kill is a ``KeyboardInterrupt`` raised from the n-th call of the trainer module's ``warmup_cosine`` (one call per
optimiser step and parameter group, plus one per group when the LR scheduler is built), i.e. in the middle of an
epoch (or, for the detector, between two steps), after at least one checkpoint was written.
"""

from __future__ import annotations

import os
import random
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from _cli_helpers import run_cli
from _detector_helpers import render_dataset
from _motion_helpers import TINY_EQ, TINY_SMTP, write_swarm_root
from sctmot.io.mot import discover_sequences

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


@pytest.fixture(autouse=True)
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def swarm_root(tmp_path_factory):
    return write_swarm_root(tmp_path_factory.mktemp("swarm"), n_seqs=2, n_frames=40)


@pytest.fixture(scope="module")
def image_root(tmp_path_factory):
    return render_dataset(tmp_path_factory.mktemp("img"), seqs=2, frames=16, size=(192, 128), n=4)


def ckpt_of(out: Path) -> Path:
    return out.with_name(out.name + ".ckpt")  # the documented rule: OUT.ckpt next to OUT


def kill_at(monkeypatch: pytest.MonkeyPatch, module, n: int) -> None:
    """Raise ``KeyboardInterrupt`` from the ``n``-th call of ``module.warmup_cosine``."""
    real, calls = module.warmup_cosine, [0]

    def wrapped(*args, **kwargs):
        calls[0] += 1
        if calls[0] == n:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "warmup_cosine", wrapped)


def scramble_process_rng() -> None:
    """What a fresh process (or a process that drew other numbers) has: nothing the resumed run may rely on."""
    torch.manual_seed(987654321)
    np.random.seed(4321)
    random.seed(1234)


def flat(obj, prefix: str = "") -> dict[str, torch.Tensor]:
    """Every tensor (and number) of a nested checkpoint, by dotted key."""
    if isinstance(obj, torch.Tensor):
        return {prefix: obj}
    if isinstance(obj, dict):
        return {k: v for key, val in obj.items() for k, v in flat(val, f"{prefix}.{key}").items()}
    if isinstance(obj, list | tuple):
        return {k: v for i, val in enumerate(obj) for k, v in flat(val, f"{prefix}[{i}]").items()}
    return {prefix: torch.tensor(float(obj))} if isinstance(obj, int | float) and not isinstance(obj, bool) else {}


def assert_same_tensors(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor], what: str) -> None:
    assert a.keys() == b.keys(), what
    differ = [k for k in a if not torch.equal(a[k], b[k])]
    assert not differ, f"{what}: {len(differ)} of {len(a)} tensors differ, e.g. {differ[:4]}"


def assert_resume_is_exact(run, module, kill_call: int, tmp_path: Path, monkeypatch, weights: tuple[str, ...],
                           killed_at: tuple[str, int]) -> None:  # fmt: skip
    """``run(out, resume)`` uninterrupted vs killed at ``kill_call`` and resumed: the same files, bit for bit.

    ``weights``: the checkpoint entries compared (besides every written ``.safetensors``); ``killed_at``: the
    checkpoint entry (``"state.epoch"``/``"step"``) and the value it must hold when the kill strikes.
    """
    full, cut = tmp_path / "full", tmp_path / "cut"
    run(full / "w.safetensors", False)
    scramble_process_rng()
    with monkeypatch.context() as m:
        kill_at(m, module, kill_call)
        with pytest.raises(KeyboardInterrupt):
            run(cut / "w.safetensors", False)
    c = torch.load(ckpt_of(cut / "w.safetensors"), weights_only=True)
    key, value = killed_at
    got = c[key] if "." not in key else c[key.split(".")[0]][key.split(".")[1]]
    assert got == value, f"the kill came at {key} = {got}, not {value}"
    scramble_process_rng()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run(cut / "w.safetensors", True)
    assert not [w for w in caught if "resum" in str(w.message)]  # a checkpoint with its random states: exact
    names = sorted(p.name for p in full.glob("*.safetensors"))
    assert names == sorted(p.name for p in cut.glob("*.safetensors")) and names
    for name in names:
        assert_same_tensors(load_file(full / name), load_file(cut / name), name)
    a, b = (torch.load(ckpt_of(d / "w.safetensors"), weights_only=True) for d in (full, cut))
    for k in weights:
        assert_same_tensors(flat(a[k]), flat(b[k]), f"checkpoint {k}")


def test_motion_resume_after_a_kill_mid_epoch_gives_the_uninterrupted_weights(swarm_root, tmp_path, monkeypatch):
    import sctmot.train.motion as mod

    seqs = discover_sequences(swarm_root)
    cfg = mod.TrainMotionConfig(
        predictor="smtp", history=8, horizon=6, epochs=3, batch_size=16, warmup_steps=4, model=TINY_SMTP,
        jitter=0.05, pan=0.5, ema_tau=20, patience=10,
    )  # fmt: skip
    steps = -(-len(mod.WindowTensors.from_sequences(seqs[:1], 8, 6, reverse=True)) // 16)
    assert steps >= 3

    def run(out, resume):
        mod.train_motion(seqs[:1], out, cfg, val_seqs=seqs[1:], resume=resume, progress=False, log=lambda s: None)

    assert_resume_is_exact(run, mod, 1 + steps + 2, tmp_path, monkeypatch, ("model", "ema", "opt"), ("state.epoch", 1))


def test_detector_resume_after_a_kill_between_checkpoints_gives_the_uninterrupted_weights(
    image_root, tmp_path, monkeypatch
):
    import sctmot.train.detector as mod
    from sctmot.models.detector.data import AugmentConfig
    from sctmot.models.detector.model import DetectorConfig

    seqs = discover_sequences(image_root)
    preset = mod.DetectorPreset(
        model=DetectorConfig.preset("nano", input_size=(192, 128)),
        train=mod.TrainConfig(iters=5, batch_size=2, optimizer="adamw", lr=0.004, warmup=2, ema_tau=5,
                              augment=AugmentConfig(crop=(96, 96)), threads=1, ckpt_every_s=0.0),
    )  # fmt: skip

    def run(out, resume):
        mod.train_detector(preset, seqs, out, resume=resume, device="cpu", progress=False)

    # the 4th step's warmup_cosine call raises: steps 0-2 are done and checkpointed
    assert_resume_is_exact(run, mod, 4, tmp_path, monkeypatch, ("model", "ema", "optimizer"), ("step", 3))


def test_appearance_resume_after_a_kill_mid_epoch_gives_the_uninterrupted_weights(image_root, tmp_path, monkeypatch):
    import sctmot.train.appearance as mod

    seqs = discover_sequences(image_root)
    cfg = mod.TrainAppearanceConfig(
        epochs=3, steps_per_epoch=3, clip=6, max_ids=4, clips_per_step=1, warmup_steps=2, val_clips=4, threads=1,
        model={"widths": [8, 16], "dim": 8},
    )  # fmt: skip

    def run(out, resume):
        mod.train_appearance(seqs[:1], out, cfg, val_seqs=seqs[1:], resume=resume, progress=False, log=None)

    assert_resume_is_exact(run, mod, 1 + 3 + 2, tmp_path, monkeypatch, ("model", "opt"), ("state.epoch", 1))


def test_assoc_resume_after_a_kill_mid_epoch_gives_the_uninterrupted_weights(image_root, tmp_path, monkeypatch):
    import sctmot.train.assoc as mod

    seqs = discover_sequences(image_root)
    cfg = mod.TrainAssocConfig(
        smtp="", appearance="", model={"f": 16, "heads": 2, "d_out": 16, "decoder_hidden": 16, "history": 4,
                                       "horizon": 4},
        app_model={"widths": [8, 16], "dim": 4}, smtp_params="all", train_appearance=True, epochs=3,
        steps_per_epoch=3, batch_size=2, clip=6, max_ids=4, warmup_steps=2, threads=1, balance=0.0,
    )  # fmt: skip

    def run(out, resume):
        mod.train_assoc(seqs[:1], out, cfg, val_seqs=seqs[1:], resume=resume, progress=False, log=None)

    calls = 2 * (1 + 3 + 2)  # the scheduler calls warmup_cosine once per parameter group (SMTP, branch)
    assert_resume_is_exact(run, mod, calls, tmp_path, monkeypatch, ("smtp", "branch", "opt"), ("state.epoch", 1))


def test_fusion_resume_after_a_kill_mid_epoch_gives_the_uninterrupted_weights(image_root, tmp_path, monkeypatch):
    import sctmot.train.fusion as mod
    from sctmot.models.detector import Detector, DetectorConfig, save_detector

    torch.manual_seed(0)
    det = tmp_path / "det.safetensors"
    save_detector(Detector(DetectorConfig.preset("nano", input_size=(128, 96))), det)
    seqs = discover_sequences(image_root)
    cfg = mod.TrainFusionConfig(detector=str(det), history=2, epochs=3, steps_per_epoch=2, batch_size=1,
                                warmup_steps=1, val_clips=2, fusion_kwargs={}, threads=1, predictor="cv")  # fmt: skip

    def run(out, resume):
        mod.train_fusion(seqs[:1], out, cfg, val_seqs=seqs[1:], resume=resume, progress=False, log=None)

    # the schedule is called once per parameter group (fusion, head) at start and per step: kill in epoch 2
    assert_resume_is_exact(run, mod, 2 * (1 + 2) + 1, tmp_path, monkeypatch, ("detector", "opt"), ("state.epoch", 1))


# ---- bad checkpoints and outputs through the CLI: one error line, exit 2 -----------------------------------------


MOTION = ["train", "motion", "--horizon", "6", "--epochs", "1", "--batch-size", "64", "--threads", "1"]


def motion_args(root: Path, out: Path, predictor: str = "eqmotion") -> list[str]:
    model = TINY_EQ if predictor == "eqmotion" else TINY_SMTP
    sets = [x for k, v in model.items() for x in ("--model", f"{k}={v}")]
    return [*MOTION, "--data", str(root), "--predictor", predictor, *sets, "--out", str(out)]


def one_error_line(capsys) -> str:
    err = [x for x in capsys.readouterr().err.splitlines() if x.strip() and not x.startswith("warning:")]
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.mark.parametrize("damage", ["random bytes", "truncated", "not a dict"])
def test_motion_resume_from_a_damaged_checkpoint_is_one_error_line(swarm_root, tmp_path, capsys, damage):
    out = tmp_path / "m.safetensors"
    if damage == "random bytes":
        ckpt_of(out).write_bytes(np.random.default_rng(0).bytes(5000))
    elif damage == "not a dict":
        torch.save([torch.zeros(2)], ckpt_of(out))
    else:
        assert run_cli(motion_args(swarm_root, out)) == 0
        blob = ckpt_of(out).read_bytes()
        ckpt_of(out).write_bytes(blob[: len(blob) // 2])
    capsys.readouterr()
    assert run_cli([*motion_args(swarm_root, out), "--resume"]) == 2
    line = one_error_line(capsys)
    assert f"error: {ckpt_of(out)}: not a sctmot training checkpoint" in line and "--resume" in line


def test_motion_resume_with_another_predictor_is_one_error_line(swarm_root, tmp_path, capsys):
    out = tmp_path / "m.safetensors"
    assert run_cli(motion_args(swarm_root, out, "eqmotion")) == 0
    capsys.readouterr()
    assert run_cli([*motion_args(swarm_root, out, "smtp"), "--resume"]) == 2
    assert "was written for predictor eqmotion, not smtp" in one_error_line(capsys)


def test_motion_resume_of_a_checkpoint_of_another_trainer_or_model_size_is_one_error_line(swarm_root, tmp_path, capsys):
    out = tmp_path / "m.safetensors"
    assert run_cli(motion_args(swarm_root, out, "eqmotion")) == 0
    c = torch.load(ckpt_of(out), weights_only=True)
    torch.save({**c, "trainer": "detector"}, ckpt_of(out))
    capsys.readouterr()
    assert run_cli([*motion_args(swarm_root, out), "--resume"]) == 2
    assert "a checkpoint of 'train detector', not of 'train motion'" in one_error_line(capsys)
    torch.save(c, ckpt_of(out))
    assert run_cli([*motion_args(swarm_root, out), "--model", "channels=8", "--resume"]) == 2
    assert "its model does not fit this run" in one_error_line(capsys)


def test_a_checkpoint_without_random_states_still_resumes_with_a_warning(swarm_root, tmp_path):
    import sctmot.train.motion as mod

    seqs = discover_sequences(swarm_root)
    cfg = mod.TrainMotionConfig(predictor="eqmotion", history=8, horizon=6, epochs=1, batch_size=64, model=TINY_EQ)
    out = tmp_path / "m.safetensors"
    mod.train_motion(seqs[:1], out, cfg, val_seqs=seqs[1:], progress=False, log=lambda s: None)
    c = torch.load(ckpt_of(out), weights_only=True)
    torch.save({k: v for k, v in c.items() if k not in ("rng", "trainer", "predictor")}, ckpt_of(out))
    lines = []
    with pytest.warns(UserWarning, match="not exact"):
        s = mod.train_motion(seqs[:1], out, mod.TrainMotionConfig(**{**vars(cfg), "epochs": 2}), val_seqs=seqs[1:],
                             resume=True, progress=False, log=lines.append)  # fmt: skip
    assert s["epochs"] == 2 and any("resumed" in x for x in lines)


def test_detector_resumes_from_a_checkpoint_of_the_old_name(image_root, tmp_path):
    import sctmot.train.detector as mod
    from sctmot.models.detector.data import AugmentConfig
    from sctmot.models.detector.model import DetectorConfig

    seqs = discover_sequences(image_root)

    def preset(iters):
        return mod.DetectorPreset(
            model=DetectorConfig.preset("nano", input_size=(192, 128)),
            train=mod.TrainConfig(iters=iters, batch_size=1, augment=AugmentConfig(crop=(64, 64)), threads=1),
        )

    out = tmp_path / "det.safetensors"
    mod.train_detector(preset(1), seqs, out, device="cpu", progress=False)
    ckpt_of(out).rename(tmp_path / "det.ckpt")  # where the detector wrote it before the one naming rule
    with pytest.warns(UserWarning, match="det.ckpt"):
        mod.train_detector(preset(2), seqs, out, resume=True, device="cpu", progress=False)
    assert torch.load(ckpt_of(out), weights_only=True)["step"] == 2


TRAIN_VERBS = {
    "motion": ["--predictor", "eqmotion"],
    "detector": ["--iters", "1"],
    "appearance": ["--epochs", "1"],
    "assoc": ["--epochs", "1", "--smtp", "nowhere", "--appearance", "nowhere"],
    "fusion": ["--epochs", "1", "--detector", "nowhere"],
}


@pytest.mark.parametrize("verb", sorted(TRAIN_VERBS))
@pytest.mark.parametrize("where", ["out is a folder", "parent is a file", "checkpoint is a folder"])
def test_an_output_that_cannot_be_written_is_an_error_before_any_work(
    verb, where, swarm_root, image_root, tmp_path, capsys
):
    out = tmp_path / "w.safetensors"
    if where == "out is a folder":
        out.mkdir()
    elif where == "parent is a file":
        (tmp_path / "file").write_text("x")
        out = tmp_path / "file" / "w.safetensors"
    else:
        ckpt_of(out).mkdir()
    root = swarm_root if verb == "motion" else image_root
    assert run_cli(["train", verb, "--data", str(root), "--out", str(out), "--threads", "1", *TRAIN_VERBS[verb]]) == 2
    line = one_error_line(capsys)
    named = {"out is a folder": out, "parent is a file": out.parent, "checkpoint is a folder": ckpt_of(out)}[where]
    assert "--out" in line and str(named) in line
    assert not out.is_file() and not ckpt_of(out).is_file()


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="needs POSIX permissions and a non-root user")
def test_an_output_folder_without_write_permission_is_an_error_before_any_work(swarm_root, tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        out = locked / "w.safetensors"
        assert run_cli(["train", "motion", "--data", str(swarm_root), "--out", str(out)]) == 2
        assert "not writable" in one_error_line(capsys)
    finally:
        locked.chmod(0o755)


@pytest.mark.parametrize("verb", sorted(TRAIN_VERBS))
@pytest.mark.parametrize("lr", ["nan", "-1", "inf", "0", "1e308"])
def test_a_learning_rate_that_is_no_rate_is_an_error_before_any_work(
    verb, lr, swarm_root, image_root, tmp_path, capsys
):
    out = tmp_path / "w.safetensors"
    root = swarm_root if verb == "motion" else image_root
    args = ["train", verb, "--data", str(root), "--out", str(out), "--threads", "1", "--lr", lr, *TRAIN_VERBS[verb]]
    assert run_cli(args) == 2
    assert re.search(r"\blr = |'--lr'", one_error_line(capsys))  # the config field, or click's range of the option
    assert not out.exists() and not ckpt_of(out).exists()


@pytest.mark.parametrize(
    ("verb", "flag", "value", "field"),
    [
        ("motion", "--val-fraction", "1.5", "val_fraction"),
        ("motion", "--max-minutes", "nan", "max_minutes"),
        ("motion", "--max-minutes", "-5", "max_minutes"),
        ("motion", "--duplicate", "nan", "duplicate"),
        ("detector", "--ckpt-every", "-1", "ckpt_every_s"),
        ("detector", "--ckpt-every", "nan", "ckpt_every_s"),
        ("appearance", "--max-minutes", "nan", "max_minutes"),
        # counts a typo makes huge ran until killed (--patience 1e15 kept early stopping from ever stopping)
        ("motion", "--epochs", "1000000000000000", "epochs"),
        ("motion", "--patience", "1000000000000000", "patience"),
        ("motion", "--batch-size", "1000000000000000", "batch_size"),
        ("motion", "--max-minutes", "1e300", "max_minutes"),
        ("detector", "--iters", "1000000000000000", "iters"),
        ("detector", "--batch-size", "1000000000000000", "batch_size"),
        ("detector", "--ckpt-every", "1e300", "ckpt_every_s"),
        ("detector", "--l1-weight", "1e308", "l1_weight"),  # trained on an infinite loss
        ("appearance", "--steps-per-epoch", "1000000000000000", "steps_per_epoch"),
        ("assoc", "--epochs", "1000000000000000", "epochs"),
        ("assoc", "--batch-size", "1000000000000000", "batch_size"),
        ("fusion", "--steps-per-epoch", "1000000000000000", "steps_per_epoch"),
        ("fusion", "--max-minutes", "1e300", "max_minutes"),
    ],
)
def test_nonsense_training_numbers_are_errors(verb, flag, value, field, swarm_root, image_root, tmp_path, capsys):
    root = swarm_root if verb == "motion" else image_root
    out = tmp_path / "w.safetensors"
    args = ["train", verb, "--data", str(root), "--out", str(out), "--threads", "1", *TRAIN_VERBS[verb], flag, value]
    assert run_cli(args) == 2
    assert f"{field} =" in one_error_line(capsys)


@pytest.mark.parametrize("device", ["tpu", "cuda:1"])
def test_train_detector_refuses_a_device_it_cannot_use(device, image_root, tmp_path, capsys):
    out = tmp_path / "w.safetensors"
    assert run_cli(["train", "detector", "--data", str(image_root), "--out", str(out), "--device", device]) == 2
    assert "--device" in one_error_line(capsys)


def test_an_assoc_control_that_trains_nothing_is_an_error(image_root, tmp_path, capsys):
    out = tmp_path / "w.safetensors"
    args = ["train", "assoc", "--data", str(image_root), "--out", str(out), "--threads", "1", "--no-embeddings"]
    assert run_cli(args + ["--epochs", "1"]) == 2  # refused with the config, before any weights are read
    assert "trains nothing" in one_error_line(capsys)


@pytest.mark.parametrize(
    ("verb", "recipe", "expect"),
    [
        ("motion", "model:\n  heads: 0\n", "heads = 0"),
        ("motion", "model:\n  f: 30\n", "must divide f = 30"),
        ("motion", "model:\n  anchor: spline\n", "anchor = 'spline'"),
        ("motion", "predictor: eqmotion\nmodel:\n  layers: 0\n", "layers = 0"),
        ("detector", "model:\n  conf_thresh: 2.0\n", "conf_thresh = 2.0"),
        ("appearance", "model:\n  parts: 0\n", "parts = 0"),
        ("appearance", "model:\n  temperature: 0.0\n", "temperature = 0.0"),
        ("appearance", "model:\n  widths: []\n", "widths"),
        ("assoc", "smtp: ''\nmodel:\n  radius: -1.0\n", "radius = -1.0"),
        ("assoc", "appearance: ''\napp_model:\n  dim: 0\n", "dim = 0"),
        ("fusion", "fusion_kwargs:\n  heads: 0\n", "heads = 0"),
        ("fusion", "fusion_kwargs:\n  window: -1\n", "window = -1"),
        ("fusion", "fusion_kwargs:\n  heads: four\n", "must be an integer"),
        ("fusion", "fusion_kwargs:\n  form: exact\n", "form = 'exact'"),
        ("fusion", "fusion: ima\nfusion_kwargs:\n  support: .nan\n", "support = nan"),
        ("detector", "train:\n  reg_weight: 1.0e+308\n", "reg_weight = 1e+308"),
        ("detector", "model:\n  input_size: [100, 100]\n", "input_size = [100, 100] must be multiples of 32"),
        ("appearance", "clips_per_step: 1000000000000000\n", "clips_per_step = 1000000000000000"),
        ("appearance", "threads: 1000000000000000\n", "threads = 1000000000000000"),
        ("fusion", "threads: -1\n", "threads = -1"),
        ("appearance", "val_clips: 1000000000000000\n", "val_clips = 1000000000000000"),
        ("assoc", "max_ids: 1000000000000000\n", "max_ids = 1000000000000000"),
        ("fusion", "val_clips: 1000000000000000\n", "val_clips = 1000000000000000"),
    ],
)
def test_model_settings_out_of_range_in_a_recipe_are_one_error_line(
    verb, recipe, expect, swarm_root, image_root, tmp_path, capsys
):
    """A recipe's model section (SMTP, EqMotion, detector, appearance branch, fusion module) is range-checked with
    the recipe: ``heads: 0`` used to end in a ZeroDivisionError, ``temperature: 0`` trained NaN; and so are its
    counts (``clips_per_step: 1e15`` filled the memory)."""
    path = tmp_path / "recipe.yaml"
    path.write_text(recipe)
    out = tmp_path / "w.safetensors"
    root = swarm_root if verb == "motion" else image_root
    args = ["train", verb, "--data", str(root), "--out", str(out), "--threads", "1", "--config", str(path)]
    assert run_cli(args) == 2
    assert expect in one_error_line(capsys)
    assert not out.exists() and not ckpt_of(out).exists()


@pytest.mark.parametrize(
    ("verb", "target"),
    [
        ("motion", "SEQ/gt/gt.txt"),
        ("motion", "SEQ/weights.safetensors"),
        ("detector", "SEQ/img1/000001.jpg"),
        ("appearance", "SEQ/seqinfo.ini"),
        ("motion", "weights.pt"),
    ],
)
def test_weights_are_written_as_safetensors_outside_the_training_sequences(
    verb, target, swarm_root, image_root, tmp_path, capsys
):
    """``train motion --out SEQ/gt/gt.txt`` used to overwrite the training data with weights, exit 0."""
    root = swarm_root if verb == "motion" else image_root
    seq = sorted(p for p in Path(root).iterdir() if p.is_dir())[0]
    out = tmp_path / target if not target.startswith("SEQ/") else seq / target.removeprefix("SEQ/")
    before = out.read_bytes() if out.exists() else None
    args = ["train", verb, "--data", str(root), "--out", str(out), "--threads", "1", *TRAIN_VERBS[verb]]
    assert run_cli(args) == 2
    line = one_error_line(capsys)
    assert "inside the input sequence" in line or ".safetensors" in line
    assert (out.read_bytes() if out.exists() else None) == before


@pytest.mark.parametrize(
    ("verb", "flag", "bundled"),
    [
        ("detector", "--init", "detector-nano-synthswarm"),
        ("fusion", "--detector", "detector-nano-synthswarm"),
        ("assoc", "--smtp", "smtp"),
        ("assoc", "--appearance", "appearance-synthswarm"),
    ],
)
def test_weights_are_not_written_over_the_weights_a_run_starts_from(verb, flag, bundled, image_root, tmp_path, capsys):
    """``train detector --init X --out X`` replaced its own starting weights, exit 0."""
    from sctmot.io.weights import resolve_weights

    start = tmp_path / "start.safetensors"
    start.write_bytes(resolve_weights(bundled).read_bytes())
    before = start.read_bytes()
    extra = ["--iters", "1"] if verb == "detector" else ["--epochs", "1"]
    args = ["train", verb, "--data", str(image_root), "--out", str(start), flag, str(start), *extra]
    assert run_cli(args) == 2
    assert "is one of this run's inputs" in one_error_line(capsys)
    assert start.read_bytes() == before


def test_a_fusion_cache_dir_that_is_a_file_is_an_error_before_any_work(image_root, tmp_path, capsys):
    """It failed once the detector was loaded and caching had started, at the tail of the caching bar."""
    cache = tmp_path / "cache"
    cache.write_text("a file\n")
    out = tmp_path / "f.safetensors"
    args = ["train", "fusion", "--data", str(image_root), "--out", str(out), "--cache-dir", str(cache)]
    assert run_cli([*args, *TRAIN_VERBS["fusion"]]) == 2
    assert one_error_line(capsys) == f"error: --cache-dir {cache}: exists and is not a folder"
    assert cache.read_text() == "a file\n" and not out.exists()
