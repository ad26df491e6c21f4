"""The bundled stage-3 detectors: what `--fusion tgstff` loads, and the same network without its fusion wherever no
tracklet has a history (the first frames, an empty sky)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from sctmot.detectors import build_detector
from sctmot.io.mot import discover_sequences
from sctmot.models.detector import load_detector
from sctmot.models.detector.weights import stage3_variants, trained_fusion
from sctmot.models.fusion import TrackPriors
from sctmot.sim import simulate_dataset

SIZE = (320, 192)  # a small input: the same weights, a fast test


def test_fusion_tgstff_on_the_bundled_detector_loads_the_trained_variant():
    assert trained_fusion("detector-nano-synthswarm", "tgstff") == "detector-nano-synthswarm-tgstff"
    assert trained_fusion("detector-nano-synthswarm", "none") == "detector-nano-synthswarm"
    assert trained_fusion("runs/mine.safetensors", "tgstff") == "runs/mine.safetensors"  # a path: as given
    assert build_detector("detector-nano-synthswarm", SIZE, "ima").model.cfg.fusion == "ima"
    det = build_detector("detector-nano-synthswarm", SIZE, "tgstff")
    assert det.uses_priors and det.model.cfg.fusion == "tgstff"
    out2 = [float(level.out2.weight.detach().abs().max()) for level in det.model.fusion.levels]
    assert min(out2) > 0  # trained: an untrained TG-STFF's Eq. 15 output projection is zero


def test_the_stage3_files_share_the_bundled_detectors_backbone_and_neck():
    """Stage 3 trains the fusion and the head; the backbone and neck stay the bundled detector's."""
    assert stage3_variants("detector-nano-synthswarm") == {
        n: f"detector-nano-synthswarm-{n}" for n in ("identity", "ima", "tgstff")
    }
    assert stage3_variants("runs/mine.safetensors") == {}
    base = load_detector("detector-nano-synthswarm").state_dict()
    for name in stage3_variants("detector-nano-synthswarm").values():
        sd = load_detector(name).state_dict()
        frozen = [k for k in base if k.startswith(("backbone.", "neck."))]
        assert frozen and all(torch.equal(sd[k], base[k]) for k in frozen)
        assert any(not torch.equal(sd[k], base[k]) for k in base if k.startswith("head."))  # fine-tuned


@pytest.mark.parametrize("priors", ["none", "masked"])
def test_without_tracklets_the_bundled_fused_detector_is_its_network_without_the_fusion(priors, tmp_path):
    simulate_dataset(tmp_path, "mini", seed=2, sequences=1, frames=2)
    seq = discover_sequences(tmp_path)[0]
    frame = cv2.imread(str(seq.image_path(1)))
    fused = load_detector("detector-nano-synthswarm-tgstff", input_size=SIZE)
    plain = load_detector("detector-nano-synthswarm-tgstff", input_size=SIZE, fusion="identity")  # same head
    p = None
    if priors == "masked":  # tracklets younger than T: present, not valid
        feats = fused.features(torch.zeros(1, 3, SIZE[1], SIZE[0]))
        hist = [torch.zeros(1, 2, fused.fusion.history, f.shape[1]) for f in feats]
        p = TrackPriors(torch.tensor([[[50.0, 40.0], [90.0, 60.0]]]), torch.full((1, 2, 2), 8.0),
                        torch.zeros(1, 2, dtype=torch.bool), hist, tuple(fused.cfg.strides))  # fmt: skip
    a, b = fused.detect(frame, p)[0], plain.detect(frame)[0]
    assert len(a.boxes) == len(b.boxes) > 0
    np.testing.assert_allclose(a.boxes.numpy(), b.boxes.numpy(), atol=1e-4)
    np.testing.assert_allclose(a.scores.numpy(), b.scores.numpy(), atol=1e-6)
