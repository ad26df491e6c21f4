"""Detector architecture: shapes per preset, fusion hook, BatchNorm folding, weights round-trip."""

from __future__ import annotations

import pytest
import torch

from sctmot.errors import SctmotError
from sctmot.models.detector.model import Detector, DetectorConfig
from sctmot.models.detector.weights import load_detector, save_detector
from sctmot.models.fusion import FUSIONS, FusionModule, TrackPriors

# YOLOX's published parameter counts (1 class differs from COCO's 80 only in the cls_preds): nano 0.91M, tiny 5.06M,
# s 8.97M. Ours with 1 class must be a little below those.
EXPECTED = {
    "nano": (64, 128, 256, 0.85e6, 0.91e6),
    "tiny": (96, 192, 384, 4.9e6, 5.06e6),
    "s": (128, 256, 512, 8.8e6, 8.97e6),
}


@pytest.mark.parametrize("preset", ["nano", "tiny", "s"])
def test_shapes_per_preset(preset: str) -> None:
    c3, c4, c5, lo, hi = EXPECTED[preset]
    model = Detector(DetectorConfig.preset(preset)).eval()
    x = torch.rand(2, 3, 64, 96) * 255
    with torch.no_grad():
        feats = model.features(x)
        out = model(x)
    assert [tuple(f.shape) for f in feats] == [(2, c3, 8, 12), (2, c4, 4, 6), (2, c5, 2, 3)]
    a = 8 * 12 + 4 * 6 + 2 * 3
    assert out.boxes.shape == (2, a, 4) and out.obj_logits.shape == (2, a) and out.cls_logits.shape == (2, a, 1)
    assert out.strides[:96].eq(8).all() and out.strides[-6:].eq(32).all()
    # cell centres of the stride-8 grid: (j + 0.5) * 8
    assert out.centers[:2].tolist() == [[4.0, 4.0], [12.0, 4.0]]
    assert lo < sum(p.numel() for p in model.parameters()) < hi
    # untrained head starts at the prior: score = 0.01 * 0.01
    assert torch.allclose(out.scores(), torch.full_like(out.scores(), 1e-4), rtol=0.5)


def test_input_must_be_multiple_of_32() -> None:
    with pytest.raises(SctmotError, match="multiple of 32"):
        Detector(DetectorConfig.preset("nano"))(torch.zeros(1, 3, 60, 64))


@pytest.mark.parametrize("size", [(100, 100), (640, 390)])
def test_an_input_size_not_a_multiple_of_32_is_refused_with_the_config(size, tmp_path) -> None:
    """A recipe's ``input_size: [100, 100]`` trained weights that detect refused frames into a run and export
    crashed on; the config refuses it, and weights that store it are one error naming the file at load."""
    with pytest.raises(SctmotError, match=r"input_size = \[.*\] must be multiples of 32"):
        DetectorConfig.preset("nano", input_size=size)
    from sctmot.config import to_dict
    from sctmot.io.weights import save_weights

    path = tmp_path / "odd.safetensors"
    model = Detector(DetectorConfig.preset("nano"))
    save_weights(path, model.state_dict(), "detector", {**to_dict(model.cfg), "input_size": list(size)})
    with pytest.raises(SctmotError, match=rf"^{path}: detector config: input_size = .* must be multiples of 32$"):
        load_detector(path)


def test_unknown_preset_and_fusion() -> None:
    with pytest.raises(SctmotError, match="unknown detector preset"):
        DetectorConfig.preset("huge")
    with pytest.raises(SctmotError, match="unknown fusion"):
        Detector(DetectorConfig.preset("nano", fusion="nope"))


def test_identity_fusion_leaves_outputs_unchanged() -> None:
    torch.manual_seed(0)
    model = Detector(DetectorConfig.preset("nano")).eval()
    x = torch.rand(1, 3, 64, 64) * 255
    priors = TrackPriors(torch.tensor([[[20.0, 30.0]]]), torch.tensor([[[6.0, 4.0]]]), torch.tensor([[True]]))
    with torch.no_grad():
        direct = model.head(model.features(x), (8, 16, 32))
        hooked = model(x, priors)
        plain = model(x)
    for a, b in [(direct, hooked), (direct, plain)]:
        assert torch.equal(a.boxes, b.boxes) and torch.equal(a.obj_logits, b.obj_logits)
        assert torch.equal(a.cls_logits, b.cls_logits)


class _ScaleFusion(FusionModule):
    """Test fusion: records its inputs and scales the finest map (a stand-in for TG-STFF)."""

    def __init__(self, channels: tuple[int, ...] = (), strides: tuple[int, ...] = (8, 16, 32), gain: float = 2.0):
        super().__init__(channels, strides)
        self.gain = gain
        self.seen: list = []

    def forward(self, features, priors):
        self.seen.append(([tuple(f.shape) for f in features], priors))
        return [features[0] * self.gain, *features[1:]]


def test_custom_fusion_plugs_in_without_changing_the_detector() -> None:
    if "test-scale" not in FUSIONS:
        FUSIONS.register("test-scale")(_ScaleFusion)
    torch.manual_seed(0)
    base = Detector(DetectorConfig.preset("nano")).eval()
    _randomise_bn(base)  # eval-mode BN with unit stats would shrink activations to ~0 (outputs = head biases)
    fused = Detector(DetectorConfig.preset("nano", fusion="test-scale", fusion_kwargs={"gain": 3.0})).eval()
    fused.load_state_dict(base.state_dict())
    assert fused.fusion.channels == (64, 128, 256) and fused.fusion.gain == 3.0
    x = torch.rand(1, 3, 64, 64) * 255
    priors = TrackPriors(torch.zeros(1, 2, 2), torch.ones(1, 2, 2), torch.ones(1, 2, dtype=torch.bool))
    with torch.no_grad():
        a, b = base(x), fused(x, priors)
    assert fused.fusion.seen[0][0] == [(1, 64, 8, 8), (1, 128, 4, 4), (1, 256, 2, 2)]
    assert fused.fusion.seen[0][1] is priors
    n8 = 64
    assert not torch.equal(a.obj_logits[:, :n8], b.obj_logits[:, :n8])  # the stride-8 level changed
    assert torch.equal(a.obj_logits[:, n8:], b.obj_logits[:, n8:])  # the others did not


def _randomise_bn(model: torch.nn.Module) -> None:
    g = torch.Generator().manual_seed(1)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.copy_(torch.randn(m.num_features, generator=g) * 0.1)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.bias.data.copy_(torch.randn(m.num_features, generator=g) * 0.1)


def test_fused_batchnorm_matches() -> None:
    model = Detector(DetectorConfig.preset("nano")).eval()
    _randomise_bn(model)
    x = torch.rand(1, 3, 64, 96) * 255
    with torch.no_grad():
        ref = model(x)
        model.fuse_for_inference()
        assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())
        out = model(x.contiguous(memory_format=torch.channels_last))
    assert torch.allclose(ref.boxes, out.boxes, rtol=1e-3, atol=1e-3)
    assert torch.allclose(ref.obj_logits, out.obj_logits, atol=1e-3)


def test_weights_round_trip(tmp_path) -> None:
    torch.manual_seed(0)
    model = Detector(DetectorConfig.preset("nano", input_size=(96, 64), conf_thresh=0.02)).eval()
    _randomise_bn(model)
    path = tmp_path / "det.safetensors"
    save_detector(model, path, {"note": "test"})
    loaded = load_detector(path)
    assert loaded.cfg == model.cfg and loaded.cfg.input_size == (96, 64)
    from sctmot.io.weights import load_weights

    assert load_weights(path).info == {"note": "test"}  # provenance in the file itself, no sidecar
    x = torch.rand(1, 3, 64, 96) * 255
    with torch.no_grad():
        assert torch.equal(model(x).boxes, loaded(x).boxes)
    assert load_detector(path, conf_thresh=0.3).cfg.conf_thresh == 0.3


def test_weights_errors(tmp_path) -> None:
    with pytest.raises(SctmotError, match="no such weights"):
        load_detector(tmp_path / "missing.safetensors")
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a safetensors file")
    with pytest.raises(SctmotError, match="not a readable safetensors"):
        load_detector(bad)
    from safetensors.torch import save_file

    other = tmp_path / "other.safetensors"
    save_file({"w": torch.zeros(1)}, str(other))
    with pytest.raises(SctmotError, match="not an sctmot weights file"):
        load_detector(other)
    from sctmot.io.weights import save_weights

    save_weights(other, {"w": torch.zeros(1)}, "smtp", {})
    with pytest.raises(SctmotError, match="holds 'smtp' weights, expected detector"):
        load_detector(other)


def test_bundled_weights_load_and_detect() -> None:
    import numpy as np

    model = load_detector("detector-nano-synthswarm")
    assert model.cfg.input_size == (704, 416) and model.cfg.depthwise and model.cfg.width == 0.25
    frame = np.full((384, 640, 3), 200, np.uint8)
    frame[100:106, 300:309] = 30  # one dark 9x6 "drone" on a flat sky
    det = model.detect(frame)[0]
    assert det.boxes.shape[1] == 4 and (det.scores >= model.cfg.conf_thresh).all()
    best = det.boxes[det.scores.argmax()]
    assert abs(float(best[0] + best[2]) / 2 - 304) < 6 and abs(float(best[1] + best[3]) / 2 - 103) < 6


def test_pre_nms_keeps_the_highest_scoring_candidates() -> None:
    """Only the ``pre_nms`` best candidates reach NMS; below that number the output does not change."""
    from sctmot.models.detector.head import HeadOutput
    from sctmot.models.detector.postprocess import postprocess

    a = 50
    centres = torch.stack([torch.arange(a) * 20.0 + 10, torch.full((a,), 10.0)], -1)  # disjoint 8x8 boxes
    out = HeadOutput(
        boxes=torch.cat([centres, torch.full((a, 2), 8.0)], -1)[None],
        obj_logits=torch.linspace(-2, 2, a)[None],
        cls_logits=torch.full((1, a, 1), 5.0),
        centers=centres,
        strides=torch.full((a,), 8.0),
    )
    every = postprocess(out, pre_nms=1000)[0]
    capped = postprocess(out, pre_nms=10)[0]
    assert len(every) == a and len(capped) == 10
    torch.testing.assert_close(capped.scores, every.scores[:10])
    assert len(postprocess(out, pre_nms=a)[0]) == a
