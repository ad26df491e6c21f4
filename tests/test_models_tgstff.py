"""TG-STFF (paper Eq. 12-17): shapes at every stride, the fast form against the literal one, the Gaussian splat,
no tracklets = no fusion, exchangeable tracklets, weights round-trip."""

from __future__ import annotations

import pytest
import torch

from sctmot.models.fusion import FUSIONS, TrackPriors, build_fusion
from sctmot.models.fusion.tgstff import TGSTFF, form_difference, gaussian_weights, roi_features

CH, ST = (16, 32, 64), (8, 16, 32)


def _inputs(n: int = 3, seed: int = 0, batch: int = 1):
    g = torch.Generator().manual_seed(seed)
    feats = [torch.randn(batch, c, 96 // s, 128 // s, generator=g) for c, s in zip(CH, ST, strict=True)]
    pos = torch.rand(batch, n, 2, generator=g) * torch.tensor([128.0, 96.0])
    wh = 4 + torch.rand(batch, n, 2, generator=g) * 20
    hist = [torch.randn(batch, n, 4, c, generator=g) for c in CH]
    return feats, TrackPriors(pos, wh, torch.ones(batch, n, dtype=torch.bool), hist, ST)


def _trained_like(m: TGSTFF, seed: int = 1, scale: float = 0.3) -> TGSTFF:
    """Every weight random (W_o2 too: at its zero initialisation every form is the identity)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in m.parameters():
            p.copy_(torch.randn(p.shape, generator=g) * scale)
    return m.eval()


def test_registered_and_shapes_kept_at_every_stride():
    m = build_fusion("tgstff", CH, ST, history=4)
    assert isinstance(m, TGSTFF) and "tgstff" in FUSIONS.names()
    feats, priors = _inputs()
    out = m(feats, priors)
    assert [o.shape for o in out] == [f.shape for f in feats]


def test_untrained_and_trackless_fusion_is_the_identity():
    m = TGSTFF(CH, ST, history=4)
    feats, priors = _inputs()
    with torch.no_grad():
        assert all(torch.equal(a, b) for a, b in zip(m(feats, priors), feats, strict=True))  # W_o2 = 0
        _trained_like(m)
        none = TrackPriors(priors.positions, priors.sizes, torch.zeros_like(priors.mask), priors.history, ST)
        assert all(a is b for a, b in zip(m(feats, none), feats, strict=True))
        assert m(feats, None) is feats


def test_fast_form_equals_the_literal_one_when_one_tracklet_s_window_covers_the_map():
    m = _trained_like(TGSTFF(CH, ST, history=4, window=64))
    feats, priors = _inputs(1)
    with torch.no_grad():
        diff = form_difference(m, feats, priors)
    assert all(d["max_abs"] < 1e-4 for d in diff), diff


def test_fast_form_eq14_is_exact_and_its_local_eq15_touches_only_the_window():
    m = _trained_like(TGSTFF(CH, ST, history=4, support=3.0, window=2))
    feats, priors = _inputs(3, seed=2)
    layer, x = m.levels[0], feats[0][0]
    f1 = x.flatten(1).T
    with torch.no_grad():
        pred, support = m.predictive_map(layer, x.shape[1:], 8, priors.positions[0], priors.sizes[0],
                                         priors.history[0][0])  # fmt: skip
        literal = m._eq14(layer, f1, layer.k1(pred), layer.v1(pred), None)
        rest = int((~support).sum())
        k = torch.cat([layer.k1(pred[support]), layer.k1.bias[None]])
        v = torch.cat([layer.v1(pred[support]), layer.v1.bias[None]])
        bias = torch.cat([torch.zeros(int(support.sum())), torch.log(torch.tensor([float(rest)]))])
        assert torch.allclose(literal, m._eq14(layer, f1, k, v, bias), atol=1e-5)  # one background key: exact
        out = m(feats, priors)[0][0].flatten(1).T
    near = torch.nn.functional.max_pool2d(support.reshape(1, 1, *x.shape[1:]).float(), 5, 1, 2).flatten() > 0
    assert 0 < int(near.sum()) < near.numel()
    assert torch.equal(out[~near], f1[~near])  # F'' = F' outside the window
    assert not torch.allclose(out[near], f1[near])


def test_gaussian_splat_is_centred_on_the_prediction_and_truncated():
    g = gaussian_weights(torch.tensor([[44.0, 28.0]]), torch.tensor([[10.0, 10.0]]), (12, 16), 8, 3.0)
    cell = int(g.argmax())
    assert (cell % 16, cell // 16) == (5, 3)  # 44 / 8 - 0.5 = 5, 28 / 8 - 0.5 = 3
    assert float(g.max()) == pytest.approx(1.0)
    assert int((g > 0).sum()) < 40  # sigma 1 cell, support 3 sigma


def test_permuting_tracklets_changes_nothing():
    m = _trained_like(TGSTFF(CH, ST, history=4), scale=0.1)  # tame logits: float summation order stays invisible
    feats, priors = _inputs(4, seed=3)
    perm = torch.tensor([2, 0, 3, 1])
    shuffled = TrackPriors(priors.positions[:, perm], priors.sizes[:, perm], priors.mask,
                           [h[:, perm] for h in priors.history], ST)  # fmt: skip
    with torch.no_grad():
        for a, b in zip(m(feats, priors), m(feats, shuffled), strict=True):
            assert torch.allclose(a, b, rtol=1e-5, atol=1e-4)  # float summation order only


def test_roi_features_max_pool_the_box_region():
    fm = torch.zeros(1, 2, 8, 8)
    fm[0, 0, 2, 3] = 5.0  # cell (x=3, y=2) at stride 8: pixels 24..32, 16..24
    out = roi_features(fm, [torch.tensor([[20.0, 12.0, 36.0, 28.0], [0.0, 40.0, 10.0, 60.0]])], 8)
    assert out.shape == (2, 2)
    assert float(out[0, 0]) > 1.0 and float(out[1, 0]) == 0.0


def test_weights_round_trip_through_safetensors(tmp_path):
    from safetensors.torch import load_file, save_file

    m = _trained_like(TGSTFF(CH, ST, history=4))
    save_file(m.state_dict(), tmp_path / "f.safetensors")
    m2 = TGSTFF(CH, ST, history=4).eval()
    m2.load_state_dict(load_file(tmp_path / "f.safetensors"))
    feats, priors = _inputs()
    with torch.no_grad():
        assert all(torch.equal(a, b) for a, b in zip(m(feats, priors), m2(feats, priors), strict=True))


def test_ima_is_the_identity_untrained_and_for_images_without_tracklets():
    from sctmot.models.fusion.ima import IMAFusion, motion_map

    m = build_fusion("ima", CH, ST)
    assert isinstance(m, IMAFusion) and not m.uses_history
    feats, priors = _inputs(3, batch=2)
    with torch.no_grad():
        assert all(torch.equal(a, b) for a, b in zip(m(feats, priors), feats, strict=True))
        _trained_like(m, scale=0.05)
        half = TrackPriors(priors.positions, priors.sizes, torch.tensor([[True] * 3, [False] * 3]), None, ST)
        out = m(feats, half)
    assert all(o.shape == f.shape for o, f in zip(out, feats, strict=True))
    assert torch.equal(out[0][1], feats[0][1]) and not torch.equal(out[0][0], feats[0][0])
    mm = motion_map(half, 0, (12, 16), 8, 2.0)
    assert mm.shape == (3, 12, 16) and float(mm[0].max()) == pytest.approx(1.0, abs=0.35)


def test_attention_trains_on_the_math_kernel_and_infers_on_the_default(monkeypatch):
    """The default CPU kernel's backward gave exploding and NaN gradient norms in stage 3 (BENCHMARKS.md)."""
    from sctmot.models.fusion import tgstff

    seen = []
    real = tgstff.F.scaled_dot_product_attention

    def spy(*args, **kwargs):
        seen.append(torch.backends.cuda.flash_sdp_enabled())  # False inside sdpa_kernel(SDPBackend.MATH)
        return real(*args, **kwargs)

    monkeypatch.setattr(tgstff.F, "scaled_dot_product_attention", spy)
    q = torch.randn(5, 8, requires_grad=True)
    k, v = torch.randn(7, 8), torch.randn(7, 8)
    trained = tgstff._attend(q, k, v, 4)
    trained.sum().backward()
    with torch.no_grad():
        inferred = tgstff._attend(q, k, v, 4)
    assert seen == [False, True]
    torch.testing.assert_close(trained.detach(), inferred, atol=1e-6, rtol=1e-5)
    assert torch.isfinite(q.grad).all()
