from __future__ import annotations

from pathlib import Path

import pytest

from sctmot.errors import SctmotError
from sctmot.io.weights import BUNDLED_DIR, load_weights, resolve_weights
from sctmot.motion.learned import LearnedPredictor
from sctmot.tracking import shared_predictor


def test_resolve_weights_path_then_bundled_name(tmp_path):
    own = tmp_path / "smtp.safetensors"
    own.write_bytes(b"x")
    assert resolve_weights(own) == own  # an existing path wins over the bundled file of that name
    assert resolve_weights("smtp") == BUNDLED_DIR / "smtp.safetensors"
    assert resolve_weights("smtp-T12.safetensors") == BUNDLED_DIR / "smtp-T12.safetensors"
    with pytest.raises(SctmotError, match="nope: no such weights file"):
        resolve_weights("nope")
    missing = tmp_path / "other" / "smtp.safetensors"  # a missing path never falls back to the bundled smtp
    with pytest.raises(SctmotError, match="other/smtp.safetensors: no such weights file$"):
        resolve_weights(missing)


def test_learned_predictors_load_bundled_files_by_name():
    assert LearnedPredictor.from_weights("smtp-T12").history == 12
    assert LearnedPredictor.from_weights("smtp-T16").history == 16
    assert shared_predictor("smtp", "smtp-T12").history == 12
    assert shared_predictor("eqmotion").kind == "eqmotion"


def test_forecast_cli_takes_a_bundled_weights_name(tmp_path):
    import json

    from _motion_helpers import write_swarm_root
    from sctmot.cli import main

    root = write_swarm_root(tmp_path / "gt", n_seqs=1, n_frames=40)
    out = tmp_path / "f.json"
    main(["forecast", "--gt", str(root), "--predictors", "cv", "--history", "12", "--weights", "t12=smtp-T12",
          "--json", str(out)])  # fmt: skip
    data = json.loads(out.read_text())["predictors"]
    assert data["t12"]["windows"] == data["cv"]["windows"] > 0


def test_weights_files_share_one_schema_and_one_error_policy(tmp_path):
    import torch

    from sctmot.io.weights import load_weights, save_weights

    p = save_weights(tmp_path / "m.safetensors", {"w": torch.arange(3.0)}, "smtp", {"f": 16}, {"command": "x"})
    w = load_weights(p, kinds=("smtp",))
    assert (w.kind, w.config, w.info, w.tensors["w"].tolist()) == ("smtp", {"f": 16}, {"command": "x"}, [0, 1, 2])
    with pytest.raises(SctmotError, match=r"m\.safetensors: holds 'smtp' weights, expected detector$"):
        load_weights(p, kinds=("detector",))
    cut = tmp_path / "cut.safetensors"
    cut.write_bytes(p.read_bytes()[:-5])  # a truncated download
    with pytest.raises(SctmotError, match=r"cut\.safetensors: not a readable safetensors file") as err:
        load_weights(cut)
    assert "\n" not in str(err.value)


def test_files_written_by_sctmot_0_1_still_load(tmp_path):
    """The two schemas before the common one: detector (format + sidecar JSON) and motion (kind/extra)."""
    import json

    import torch
    from safetensors.torch import save_file

    from sctmot.io.weights import load_weights

    det = tmp_path / "det.safetensors"
    save_file({"w": torch.zeros(1)}, str(det), metadata={"format": "sctmot-detector", "config": '{"width": 0.25}'})
    det.with_suffix(".json").write_text(json.dumps({"config": {"width": 0.25}, "step": 7}))
    w = load_weights(det, kinds=("detector",))
    assert (w.kind, w.config, w.info) == ("detector", {"width": 0.25}, {"step": 7})
    mot = tmp_path / "mot.safetensors"
    save_file({"w": torch.zeros(1)}, str(mot), metadata={"kind": "smtp", "config": "{}", "extra": '{"epoch": 3}'})
    assert load_weights(mot).info == {"epoch": 3}


def test_forecast_rejects_weights_of_another_kind_under_a_registered_name(tmp_path):
    from sctmot.motion.specs import build_predictors

    with pytest.raises(SctmotError, match="holds 'smtp' weights, expected eqmotion"):
        build_predictors([], {"eqmotion": "smtp"}, 8, 12)
    with pytest.raises(SctmotError, match="analytic and takes no weights"):
        build_predictors([], {"kalman": "smtp"}, 8, 12)
    assert build_predictors([], {"mine": "smtp"}, 8, 12)["mine"].kind == "smtp"  # a new label takes any kind


def test_save_weights_is_atomic_a_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    import safetensors.torch
    import torch

    from sctmot.io.weights import load_weights, save_weights

    out = tmp_path / "w.safetensors"
    save_weights(out, {"a": torch.ones(2)}, "smtp", {"x": 1})
    before = out.read_bytes()

    def dies(tensors, filename, metadata=None):
        Path(filename).write_bytes(b"half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(safetensors.torch, "save_file", dies)
    with pytest.raises(KeyboardInterrupt):
        save_weights(out, {"a": torch.zeros(2)}, "smtp", {"x": 2})
    assert out.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["w.safetensors"]
    assert load_weights(out).config == {"x": 1}


def test_a_file_saved_on_a_base_keeps_only_its_own_tensors_and_loads_whole(tmp_path):
    import torch
    from safetensors import safe_open

    from sctmot.io.weights import load_weights, save_weights

    base = {"a": torch.ones(3), "b": torch.arange(4.0), "c": torch.zeros(2)}
    save_weights(tmp_path / "base.safetensors", base, "toy", {"n": 1})
    changed = {**base, "b": torch.arange(4.0) + 1, "d": torch.full((2,), 5.0)}  # one changed, one new
    save_weights(tmp_path / "slim.safetensors", changed, "toy", {"n": 2}, {"note": "x"}, base="base")
    with safe_open(str(tmp_path / "slim.safetensors"), "pt") as fh:
        assert sorted(fh.keys()) == ["b", "d"]
    w = load_weights(tmp_path / "slim.safetensors", kinds=("toy",))
    assert w.config == {"n": 2} and w.info == {"note": "x"}
    assert sorted(w.tensors) == ["a", "b", "c", "d"]
    assert all(torch.equal(w.tensors[k], v) for k, v in changed.items())
    # a dtype change is a change, not an equal tensor
    save_weights(tmp_path / "half.safetensors", {**base, "a": torch.ones(3, dtype=torch.float16)}, "toy", {},
                 base="base.safetensors")  # fmt: skip
    assert load_weights(tmp_path / "half.safetensors").tensors["a"].dtype == torch.float16


def test_a_file_on_a_base_refuses_a_changed_missing_or_self_base(tmp_path):
    import torch

    from sctmot.io.weights import load_weights, save_weights

    save_weights(tmp_path / "base.safetensors", {"a": torch.ones(3)}, "toy", {})
    save_weights(tmp_path / "slim.safetensors", {"a": torch.ones(3), "b": torch.ones(1)}, "toy", {}, base="base")
    save_weights(tmp_path / "base.safetensors", {"a": torch.zeros(3)}, "toy", {})  # the base retrained
    with pytest.raises(SctmotError, match="slim.safetensors: made on top of 'base', but .* SHA-256 differs"):
        load_weights(tmp_path / "slim.safetensors")
    (tmp_path / "base.safetensors").unlink()
    with pytest.raises(SctmotError, match="made on top of 'base': no such weights file beside it nor bundled"):
        load_weights(tmp_path / "slim.safetensors")
    with pytest.raises(SctmotError, match="base 'nope' of .*: no such weights file"):
        save_weights(tmp_path / "x.safetensors", {"a": torch.ones(3)}, "toy", {}, base="nope")
    save_weights(tmp_path / "y.safetensors", {"a": torch.ones(3)}, "toy", {})
    with pytest.raises(SctmotError, match="cannot be its own base"):
        save_weights(tmp_path / "y.safetensors", {"a": torch.ones(3)}, "toy", {}, base="y")
    save_weights(tmp_path / "other.safetensors", {"a": torch.ones(3)}, "other", {})
    with pytest.raises(SctmotError, match="holds 'other' weights, expected toy"):
        save_weights(tmp_path / "z.safetensors", {"a": torch.ones(3)}, "toy", {}, base="other")


def test_bundled_stage3_detectors_store_only_what_stage3_trained_on_the_bundled_detector():
    from safetensors import safe_open

    from sctmot.io.weights import read_metadata

    for fusion in ("identity", "tgstff", "ima"):
        path, meta = read_metadata(f"detector-nano-synthswarm-{fusion}")
        assert meta["base"] == "detector-nano-synthswarm"
        with safe_open(str(path), "pt") as fh:  # the fusion and the fine-tuned head
            assert all(k.startswith(("fusion.", "head.")) for k in fh.keys())  # noqa: SIM118 (no iterator)


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_written_files_get_the_umask_permissions_not_safetensors_owner_only(tmp_path, umask):
    import os
    import stat

    import torch

    from sctmot.io.atomic import atomic_path
    from sctmot.io.weights import save_weights

    old = os.umask(umask)
    try:
        path = save_weights(tmp_path / "w.safetensors", {"a": torch.zeros(2)}, "smtp", {})
        with atomic_path(tmp_path / "r.txt") as tmp:
            tmp.write_text("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    assert stat.S_IMODE((tmp_path / "r.txt").stat().st_mode) == 0o666 & ~umask


def test_a_link_is_replaced_not_written_through_and_a_device_or_fifo_written_into(tmp_path):
    """A rename over ``/dev/null`` (root may) put a plain file in place of the device; writing through a results
    link that points at a gt file would overwrite the gt."""
    import os
    import stat
    import threading

    from sctmot.io.atomic import atomic_path

    target, link = tmp_path / "real.json", tmp_path / "link.json"
    target.write_text("old")
    link.symlink_to(target)
    with atomic_path(link) as tmp:
        tmp.write_text("new")
    assert not link.is_symlink() and link.read_text() == "new" and target.read_text() == "old"

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    with atomic_path(fifo) as tmp:
        tmp.write_bytes(b"report")
    reader.join(10)
    assert got == [b"report"] and stat.S_ISFIFO(fifo.stat().st_mode)

    with atomic_path("/dev/null") as tmp:
        tmp.write_text("discarded")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode) and not tmp.exists()


@pytest.mark.parametrize("name", ["detector-nano-synthswarm", "appearance-synthswarm"])
def test_weights_whose_config_does_not_build_their_tensors_are_one_error(name, tmp_path):
    """A state_dict RuntimeError of hundreds of lines used to come out of detect, export, eval-appearance, ..."""
    import json

    from safetensors import safe_open
    from safetensors.torch import load_file, save_file

    from sctmot.models.appearance import load_appearance
    from sctmot.models.detector import load_detector

    src = resolve_weights(name)
    with safe_open(str(src), "pt") as f:
        meta = f.metadata()
    config = json.loads(meta["config"])
    config |= {"widths": [8, 16, 32]} if "widths" in config else {"width": 0.5}
    load = load_appearance if "widths" in config else load_detector
    save_file(load_file(str(src)), str(tmp_path / "other.safetensors"), {**meta, "config": json.dumps(config)})
    save_file(load_file(str(src)), str(tmp_path / "list.safetensors"), {**meta, "config": "[1, 2]"})
    with pytest.raises(SctmotError, match="weights do not match .*size mismatch"):
        load(str(tmp_path / "other.safetensors"))
    with pytest.raises(SctmotError, match="config and info must be JSON objects"):
        load(str(tmp_path / "list.safetensors"))


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_weights_holding_nan_or_inf_are_one_error_naming_the_tensor(value, tmp_path):
    """A detector of NaNs detected nothing without a word (detect, eval-detector), exported an ONNX of NaNs and
    crashed train detector --init deep in its loss ("all elements of input should be between 0 and 1")."""
    from safetensors import safe_open
    from safetensors.torch import load_file, save_file

    from sctmot.io.weights import load_weights

    src = resolve_weights("detector-nano-synthswarm")
    with safe_open(str(src), "pt") as f:
        meta = f.metadata()
    tensors = load_file(str(src))
    name = next(k for k, t in tensors.items() if t.is_floating_point())
    tensors[name].view(-1)[0] = value
    save_file(tensors, str(tmp_path / "bad.safetensors"), meta)
    with pytest.raises(SctmotError, match=f"bad.safetensors: weights hold NaN or inf values in {name}$"):
        load_weights(tmp_path / "bad.safetensors", kinds=("detector",))


def test_memory_running_out_while_reading_weights_is_a_memory_error_not_a_damaged_file(tmp_path, monkeypatch):
    """Under a memory limit safetensors' ENOMEM was reported as "not a readable safetensors file" of the bundled
    weights (exit 2), not as memory running out (audit 5, O1)."""
    import safetensors.torch

    def no_memory(*args, **kwargs):
        raise RuntimeError("Cannot allocate memory (os error 12)")

    monkeypatch.setattr(safetensors.torch, "load_file", no_memory)
    with pytest.raises(MemoryError, match="reading .*smtp.safetensors: Cannot allocate memory"):
        load_weights("smtp")
