"""SMTP (Eq. 1-11): shapes, masks, permutation equivariance, causality, single agent, embeddings."""

import copy

import numpy as np
import pytest
import torch
from torch.nn import functional as F

from _motion_helpers import tiny_smtp
from sctmot.errors import SctmotError
from sctmot.models.smtp import SMTP, CausalDilatedConv, motion_loss, nearest_neighbours, swarm_velocity_frame
from sctmot.motion.geometry import anchor_forecast, first_differences, swarm_mean


@pytest.fixture(
    scope="module",
    params=[{}, {"motion_queries": True}, {"decode": "last"}],
    ids=["paper-queries", "motion-queries", "last-step-decoder"],
)
def model(request) -> SMTP:
    torch.manual_seed(0)
    m = SMTP(tiny_smtp(**request.param)).eval()
    torch.nn.init.normal_(m.decoder[-1].weight, std=0.5)  # the cv-anchored decoder starts at zero
    return m


def _swarm(b: int = 2, n: int = 5, t: int = 8, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    start = torch.rand(b, n, 1, 2, generator=g) * 0.6 + 0.2
    vel = (torch.rand(b, n, 1, 2, generator=g) - 0.5) * 0.02
    return start + vel * torch.arange(t, dtype=torch.float32)[:, None]


def test_output_shape_and_finite(model):
    out = model(_swarm(), torch.ones(2, 5, dtype=torch.bool))
    assert out.shape == (2, 5, 12, 2)
    assert torch.isfinite(out).all()


def test_padded_agents_do_not_change_real_agents(model):
    pos = _swarm(1, 3)
    base = model(pos, torch.ones(1, 3, dtype=torch.bool))
    junk = torch.cat([pos, torch.rand(1, 4, 8, 2) * 5], 1)  # 4 padded agents with garbage values
    mask = torch.tensor([[True] * 3 + [False] * 4])
    with torch.no_grad():
        padded = model(junk, mask)
    torch.testing.assert_close(padded[:, :3], base, atol=1e-5, rtol=1e-5)


def test_permutation_equivariance(model):
    pos = _swarm(1, 6, seed=3)
    mask = torch.ones(1, 6, dtype=torch.bool)
    perm = torch.tensor([3, 0, 5, 1, 4, 2])
    with torch.no_grad():
        out, out_p = model(pos, mask), model(pos[:, perm], mask)
    torch.testing.assert_close(out_p, out[:, perm], atol=1e-5, rtol=1e-5)


def test_translation_invariant_displacements(model):
    pos = _swarm(1, 4, seed=7)
    mask = torch.ones(1, 4, dtype=torch.bool)
    shift = torch.tensor([0.13, -0.08])
    with torch.no_grad():
        a, b = model(pos, mask), model(pos + shift, mask)
    torch.testing.assert_close(b, a + shift, atol=1e-5, rtol=1e-5)


def test_forward_is_the_last_position_plus_the_displacement(model):
    pos, mask = _swarm(2, 5, seed=4), torch.tensor([[True, True, False, True, True]] * 2)
    with torch.no_grad():
        out, d = model(pos, mask), model.displacement(pos, mask)
    torch.testing.assert_close(out, (pos * mask[..., None, None])[:, :, -1:] + d)
    assert model.translation_equivariant and not SMTP(tiny_smtp(swarm_frame="image")).translation_equivariant


def test_the_predictor_rounds_to_the_swarm_not_the_image():
    """Pixel forecasts are the last centre in float64 plus a float32 displacement of swarm-relative inputs, so a
    swarm in the far corner of a 1920 px image is forecast within 1e-4 px of the float64 model (a coordinate
    near 1 in float32 alone rounds to 1.1e-4 px)."""
    from sctmot.motion.learned import LearnedPredictor

    p = LearnedPredictor.from_weights("smtp")
    rng = np.random.default_rng(0)
    pos = np.cumsum(rng.normal(0, 3, (2, 12, 8, 2)), 2) + rng.uniform((1400, 700), (1900, 1070), (2, 12, 1, 2))
    mask = np.ones((2, 12), bool)
    m64 = copy.deepcopy(p.model).double()
    with torch.no_grad():
        ref = m64(torch.from_numpy(pos / [1920.0, 1080.0]), torch.from_numpy(mask)).numpy() * [1920.0, 1080.0]
    np.testing.assert_allclose(p.predict(pos, mask, (1920, 1080)), ref, atol=1e-4, rtol=0)


def test_a_padded_agent_with_nan_changes_no_forecast():
    from sctmot.motion.learned import LearnedPredictor

    p = LearnedPredictor.from_weights("smtp")
    pos = np.cumsum(np.random.default_rng(0).normal(0, 2, (1, 5, 8, 2)), 2) + 500.0
    mask = np.array([[True, True, True, True, False]])
    ref = p.predict(pos, mask, (1920, 1080))
    pos[0, 4] = np.nan  # what a caller may leave in a padded row
    np.testing.assert_array_equal(p.predict(pos, mask, (1920, 1080)), ref)


@pytest.mark.parametrize("angle", [0.7, 2.5, -1.9])
def test_swarm_velocity_frame_is_rotation_equivariant(model, angle):
    """Rotating the whole swarm (about any point) rotates the forecast: the model works in the
    swarm's own frame (x-axis along the swarm mean velocity)."""
    pos = _swarm(1, 5, seed=11)
    mask = torch.ones(1, 5, dtype=torch.bool)
    c, s = np.cos(angle), np.sin(angle)
    rot = torch.tensor([[c, -s], [s, c]], dtype=torch.float32)
    centre = torch.tensor([0.5, 0.4])
    with torch.no_grad():
        out = model(pos, mask)
        out_r = model((pos - centre) @ rot.T + centre, mask)
    torch.testing.assert_close(out_r, (out - centre) @ rot.T + centre, atol=1e-5, rtol=1e-4)


def test_swarm_velocity_frame_is_scale_equivariant(model):
    """Zooming the swarm about a point (a faster, larger swarm) zooms the forecast: no absolute speed.
    (Holds while the swarm speed stays above ``speed_floor`` and the neighbour sets within radius L stay.)"""
    drift = torch.tensor([0.01, -0.004]) * torch.arange(8.0)[:, None]  # (T, 2) the swarm's common motion
    pos = (_swarm(1, 5, seed=11) - 0.5) * 0.3 + 0.5 + drift
    mask = torch.ones(1, 5, dtype=torch.bool)
    centre = torch.tensor([0.3, 0.6])
    with torch.no_grad():
        out = model(pos, mask)
        out_z = model((pos - centre) * 1.7 + centre, mask)
    torch.testing.assert_close(out_z, (out - centre) * 1.7 + centre, atol=1e-5, rtol=1e-4)


def test_swarm_velocity_frame_axes_and_floor():
    pos = torch.zeros(2, 3, 8, 2)
    pos[0, :, :, 1] = torch.arange(8.0) * 0.01  # moving down the image at 0.01 per frame
    mask = torch.tensor([[True] * 3, [True, False, False]])
    rot, speed = swarm_velocity_frame(pos, mask, floor=0.002)
    torch.testing.assert_close(rot[0], torch.tensor([[0.0, 1.0], [-1.0, 0.0]]))
    torch.testing.assert_close(speed, torch.tensor([0.01, 0.002]))  # a standing swarm: image axes, floor
    torch.testing.assert_close(rot[1], torch.eye(2))


def test_single_agent_works(model):
    out = model(_swarm(1, 1), torch.ones(1, 1, dtype=torch.bool))
    assert out.shape == (1, 1, 12, 2) and torch.isfinite(out).all()


def test_batch_items_are_independent(model):
    pos = _swarm(3, 4, seed=5)
    mask = torch.ones(3, 4, dtype=torch.bool)
    with torch.no_grad():
        full, one = model(pos, mask), model(pos[1:2], mask[1:2])
    torch.testing.assert_close(full[1:2], one, atol=1e-5, rtol=1e-5)


def test_causal_conv_does_not_see_the_future():
    torch.manual_seed(0)
    conv = CausalDilatedConv(6, 5, kernel=3, dilation=2)
    s = torch.randn(2, 8, 6)
    s2 = s.clone()
    s2[:, 5:] += 10.0  # change steps 5..7
    a, b = conv(s), conv(s2)
    torch.testing.assert_close(a[:, :5], b[:, :5])
    assert not torch.allclose(a[:, 5:], b[:, 5:])


@pytest.mark.parametrize("motion_queries", [False, True])
def test_encoder_is_causal_over_time(motion_queries):
    """With the causal attention mask, steps < tau of O_st do not depend on inputs at steps >= tau
    (checked by hooking the conv output, (B, N, T, C)). Needs the image-axes frame: the swarm-velocity frame is
    defined by the whole history (first to last frame), so there every step sees the last one."""
    torch.manual_seed(0)
    model = SMTP(tiny_smtp(swarm_frame="first", motion_queries=motion_queries)).eval()
    seen = []
    h = model.conv.register_forward_hook(lambda m, i, o: seen.append(o.detach()))
    pos = _swarm(1, 4)
    pos2 = pos.clone()
    pos2[:, :, 6:] += 0.05
    mask = torch.ones(1, 4, dtype=torch.bool)
    with torch.no_grad():
        model(pos, mask)
        model(pos2, mask)
    h.remove()
    torch.testing.assert_close(seen[0][..., :6, :], seen[1][..., :6, :], atol=1e-6, rtol=1e-6)
    assert not torch.allclose(seen[0][..., 6:, :], seen[1][..., 6:, :])


def test_embeddings_are_used(model):
    pos = _swarm(1, 3)
    mask = torch.ones(1, 3, dtype=torch.bool)
    with torch.no_grad():
        zero = model(pos, mask)
        explicit_zero = model(pos, mask, torch.zeros(1, 3, 8, 8))
        emb = model(pos, mask, torch.randn(1, 3, 8, 8))
    torch.testing.assert_close(zero, explicit_zero)
    assert not torch.allclose(zero, emb)


@pytest.mark.parametrize("anchor", ["cv-gain", "cv"])
def test_untrained_cv_anchor_is_constant_velocity(anchor):
    torch.manual_seed(0)
    pos = _swarm(1, 3)
    cfg = tiny_smtp()
    cfg.anchor = anchor
    out = SMTP(cfg).eval()(pos, torch.ones(1, 3, dtype=torch.bool))
    v = (pos[:, :, -1] - pos[:, :, 0]) / 7
    expect = pos[:, :, -1:] + torch.arange(1, 13, dtype=torch.float32)[:, None] * v[:, :, None]
    torch.testing.assert_close(out, expect)


def test_untrained_kalman_anchor_is_the_kalman_filter():
    from sctmot.motion.kalman import KalmanPredictor

    torch.manual_seed(0)
    pos = _swarm(1, 3)
    out = SMTP(tiny_smtp(anchor="kalman")).eval()(pos, torch.ones(1, 3, dtype=torch.bool))
    sizes = np.full((1, 3, 8, 2), 20.0)  # the filter's gains do not depend on the box size
    expect = KalmanPredictor(history=8, horizon=12).predict(
        pos.numpy() * 640, np.ones((1, 3), bool), (640, 480), sizes=sizes
    )
    np.testing.assert_allclose(out.detach().numpy() * 640, expect, atol=1e-3)


def test_cv_gain_reproduces_a_held_frame():
    """Gain -1 at step 1 and residual 0: the first future frame repeats the last position (a held box)."""
    torch.manual_seed(0)
    m = SMTP(tiny_smtp(anchor="cv-gain", swarm_frame="first")).eval()
    with torch.no_grad():
        bias = torch.zeros(12, 3)
        bias[0, 2] = -1.0
        m.decoder[-1].bias.copy_(bias.reshape(-1))
        pos = _swarm(1, 2)
        out = m(pos, torch.ones(1, 2, dtype=torch.bool))
    v = (pos[:, :, -1] - pos[:, :, 0]) / 7
    torch.testing.assert_close(out[:, :, 0], pos[:, :, -1])
    torch.testing.assert_close(out[:, :, 3], pos[:, :, -1] + 3 * v)


def test_unknown_decode_is_an_error():
    with pytest.raises(SctmotError, match="decode"):
        SMTP(tiny_smtp(decode="mean"))


def test_wrong_history_length_is_an_error(model):
    with pytest.raises(ValueError, match="T=8"):
        model(_swarm(t=5), torch.ones(2, 5, dtype=torch.bool))


def test_swarm_mean_ignores_padding():
    x = torch.tensor([[[[1.0, 1.0]], [[3.0, 5.0]], [[100.0, 100.0]]]])  # (1, 3, 1, 2)
    m = swarm_mean(x, torch.tensor([[True, True, False]]))
    assert m.tolist() == [[[[2.0, 3.0]]]]


def test_nearest_neighbours_radius_and_mask():
    last = torch.tensor([[[0.0, 0.0], [0.1, 0.0], [0.3, 0.0], [0.05, 0.0]]])
    idx, valid = nearest_neighbours(last, torch.tensor([[True, True, True, False]]), k=2, radius=0.25)
    assert idx[0, 0][valid[0, 0]].tolist() == [1]  # agent 2 (0.3 away) is beyond L, agent 3 is padding
    assert sorted(idx[0, 1][valid[0, 1]].tolist()) == [0, 2]
    assert 3 not in idx[0][valid[0]].tolist()  # padded agent never a neighbour


def test_motion_loss_is_mean_euclidean_over_scored_agents():
    pred = torch.zeros(1, 2, 2, 2)
    tgt = torch.tensor([[[[3.0, 4.0], [0.0, 1.0]], [[100.0, 0.0], [0.0, 0.0]]]])
    loss = motion_loss(pred, tgt, torch.tensor([[True, False]]))
    assert float(loss) == pytest.approx(3.0)  # (5 + 1) / 2; agent 2 excluded


def test_predictor_wrapper_pixels_round_trip(tmp_path):
    from sctmot.motion.learned import LearnedPredictor, save_model

    torch.manual_seed(1)
    m = SMTP(tiny_smtp())
    save_model(m, "smtp", tmp_path / "s.safetensors")
    p = LearnedPredictor.from_weights(tmp_path / "s.safetensors")
    pos = _swarm(1, 3).numpy() * np.array([640.0, 480.0])
    out = p.predict(pos, np.ones((1, 3), bool), (640, 480))
    with torch.no_grad():
        ref = m.eval()(torch.tensor(pos / np.array([640.0, 480.0]), dtype=torch.float32), torch.ones(1, 3, dtype=bool))
    np.testing.assert_allclose(out, ref.numpy() * np.array([640.0, 480.0]), rtol=1e-5, atol=1e-3)


def test_weights_without_decode_field_load_as_last_step_decoder(tmp_path):
    """Files written before ``decode`` existed hold no such key: they load as the decoder they were trained with."""
    import json

    from safetensors import safe_open
    from safetensors.torch import load_file, save_file

    from sctmot.motion.learned import load_model, save_model

    torch.manual_seed(2)
    old = SMTP(tiny_smtp(decode="last"))
    save_model(old, "smtp", tmp_path / "new.safetensors")
    with safe_open(str(tmp_path / "new.safetensors"), framework="pt") as fh:
        meta = fh.metadata()
    config = json.loads(meta["config"])
    del config["decode"]
    meta["config"] = json.dumps(config)
    save_file(load_file(str(tmp_path / "new.safetensors")), str(tmp_path / "old.safetensors"), metadata=meta)
    loaded, kind, _ = load_model(tmp_path / "old.safetensors")
    assert kind == "smtp" and loaded.config.decode == "last"
    x, mask = _swarm(1, 3), torch.ones(1, 3, dtype=torch.bool)
    with torch.no_grad():
        torch.testing.assert_close(loaded(x, mask), old.eval()(x, mask))


@pytest.mark.parametrize("motion_queries", [False, True])
def test_spatial_attention_is_per_agent_only_with_motion_queries(motion_queries):
    """With E = 0 the paper's Eq. 7 queries are equal for all agents, so its output is one vector per frame
    (computed once); ``motion_queries`` makes it differ per agent."""
    torch.manual_seed(0)
    model = SMTP(tiny_smtp(motion_queries=motion_queries)).eval()
    seen = []
    h = model.spatial_att.out_proj.register_forward_hook(lambda m, i, o: seen.append(o.detach()))
    with torch.no_grad():
        model(_swarm(1, 4, seed=2), torch.ones(1, 4, dtype=torch.bool))
    h.remove()
    out = seen[0]  # (B, T, N_queries, f)
    if motion_queries:
        assert out.shape[2] == 4 and not torch.allclose(out, out[:, :, :1].expand_as(out), atol=1e-6)
    else:
        assert out.shape[2] == 1


def _literal_forward(model: SMTP, positions, mask, embeddings=None):
    """Eq. 2-10 written out one layer at a time with the model's own modules (nn.MultiheadAttention, Conv1d,
    A_ij for every neighbour pair): the reference the folded forward must reproduce."""
    c, (b, n, t, _) = model.config, positions.shape
    pos = positions * mask[:, :, None, None]
    p, v = pos, first_differences(pos)
    if c.swarm_frame == "velocity":
        rot, speed = swarm_velocity_frame(pos, mask, c.speed_floor)
        p = torch.einsum("bij,bntj->bnti", rot, pos) * mask[:, :, None, None]
        v = first_differences(p) / speed[:, None, None, None]
        p = p / (speed * (t - 1))[:, None, None, None]
        rel, sw, v_mul = torch.asinh(p - swarm_mean(p, mask)), swarm_mean(p, mask) - swarm_mean(p, mask)[:, :, :1], 1.0
    else:
        c_sw = swarm_mean(p, mask)
        ref = c_sw[:, :, :1] if c.swarm_frame == "first" else 0.5
        rel, sw, v_mul = (p - c_sw) * c.pos_scale, (c_sw - ref) * c.pos_scale, c.vel_scale
    v_sw = swarm_mean(v, mask)
    cc = model.w_c(rel) + model.w_c_sw(sw)  # Eq. 2
    vv = model.w_v((v - v_sw) * v_mul) + model.w_v_sw(v_sw * v_mul)
    ee = model.w_e(embeddings if embeddings is not None else torch.zeros(b, n, t, c.embed_dim)) + model.time_embed
    m = model.w_fuse(torch.cat([cc, vv], -1))  # Eq. 3
    q = (ee + m if c.motion_queries else ee).reshape(b * n, t, -1)  # Eq. 4
    causal = torch.ones(t, t, dtype=torch.bool).triu(1) if c.causal_attention else None
    tm, _ = model.temporal_att(q, m.reshape(b * n, t, -1), m.reshape(b * n, t, -1), attn_mask=causal)
    tm = model.mlp_t(tm).reshape(b, n, t, -1)
    idx, valid = nearest_neighbours(pos[:, :, -1], mask, c.neighbours, c.radius * np.sqrt(2.0))  # Eq. 5-6
    inter = torch.zeros_like(vv)
    for bi in range(b):
        for i in range(n):
            for j, ok in zip(idx[bi, i].tolist(), valid[bi, i].tolist(), strict=True):
                if ok:
                    nb = model.w_neighbor(cc[bi, i] - cc[bi, j])
                    inter[bi, i] += model.w_ne_fuse(torch.cat([vv[bi, i], vv[bi, j], nb], -1))
    a = model.w_a(torch.cat([vv, inter], -1)) + cc
    qs = (ee + a if c.motion_queries else ee).transpose(1, 2).reshape(b * t, n, -1)  # Eq. 7
    ks = a.transpose(1, 2).reshape(b * t, n, -1)
    pad = (~mask)[:, None, :].expand(b, t, n).reshape(b * t, n)
    g, _ = model.spatial_att(qs, ks, ks, key_padding_mask=pad)
    s = torch.cat([tm, g.reshape(b, t, n, -1).transpose(1, 2)], -1).reshape(b * n, t, -1)  # Eq. 8-9
    x = s.transpose(1, 2)
    conv, pad = model.conv, (c.kernel - 1) * c.dilation
    u = conv.conv2(F.pad(F.silu(conv.conv1(F.pad(x, (pad, 0)))), (pad, 0))).transpose(1, 2)
    o = model.w_res(s) + u
    z = o[:, -1] if c.decode == "last" else o.reshape(b * n, -1)  # Eq. 10
    raw = model.decoder(z).reshape(b, n, c.horizon, -1)
    res = raw[..., :2] / c.disp_scale
    if c.swarm_frame == "velocity":
        res = torch.einsum("bji,bnpj->bnpi", rot, raw[..., :2]) * speed[:, None, None, None]
    if c.anchor == "cv-gain":
        steps = torch.cumsum(1 + raw[..., 2], -1)
        return pos[:, :, -1:] + steps[..., None] * ((pos[:, :, -1] - pos[:, :, 0]) / (t - 1))[:, :, None] + res
    return anchor_forecast(pos, c.horizon, c.anchor) + res


@pytest.mark.parametrize(
    ("overrides", "n", "with_embeddings"),
    [
        ({}, 5, False),
        ({"motion_queries": True}, 5, False),
        ({}, 5, True),
        ({"decode": "last"}, 4, False),
        ({"swarm_frame": "first", "neighbours": 3, "radius": 2.0}, 6, True),
        ({}, 1, False),
        ({"swarm_frame": "image", "anchor": "cv-gain", "causal_attention": False}, 5, False),
        ({"kernel": 2, "dilation": 1, "anchor": "last", "motion_queries": True}, 4, True),
    ],
)
def test_folded_forward_equals_the_literal_equations(overrides, n, with_embeddings):
    """The forward folds Eq. 2-6's linear maps into the attention projections and computes shared queries
    once; it must give the literal layer-by-layer result (padded agents and a lone agent included)."""
    torch.manual_seed(0)
    model = SMTP(tiny_smtp(**overrides)).eval()
    for p in model.parameters():
        torch.nn.init.normal_(p, std=0.2)
    pos = _swarm(3, n, seed=4)
    mask = torch.ones(3, n, dtype=torch.bool)
    mask[1, n // 2 + 1 :] = False
    emb = torch.randn(3, n, 8, model.config.embed_dim) if with_embeddings else None
    with torch.no_grad():
        got, want = model(pos, mask, emb), _literal_forward(model, pos, mask, emb)
    sel = mask[..., None, None].expand_as(got)
    torch.testing.assert_close(got[sel], want[sel], rtol=1e-4, atol=1e-4 * float(want[sel].abs().max()))


def test_folded_weights_follow_weight_changes():
    """At inference the folded products are cached; changing a weight (an optimiser step, loading a state
    dict) must invalidate them, and in training the folds carry gradients to every layer they compose."""
    torch.manual_seed(0)
    model = SMTP(tiny_smtp()).eval()
    torch.nn.init.normal_(model.decoder[-1].weight, std=0.5)
    pos, mask = _swarm(1, 4, seed=5), torch.ones(1, 4, dtype=torch.bool)
    with torch.inference_mode():
        before = model(pos, mask)
    with torch.no_grad():
        model.w_ne_fuse.weight.add_(0.5)
    with torch.inference_mode():
        after = model(pos, mask)
    with torch.no_grad():
        torch.testing.assert_close(after, _literal_forward(model, pos, mask), rtol=1e-4, atol=1e-5)
    assert not torch.allclose(before, after)
    model.train()
    model(pos, mask).square().sum().backward()
    for layer in (model.w_c, model.w_v_sw, model.w_fuse, model.w_neighbor, model.w_ne_fuse, model.w_a):
        assert layer.weight.grad is not None and layer.weight.grad.abs().sum() > 0


def test_model_built_under_inference_mode_predicts():
    """Parameters made under inference_mode have no version counter; the fold cache must not need one."""
    with torch.inference_mode():
        model = SMTP(tiny_smtp()).eval()
        out = model(_swarm(1, 3), torch.ones(1, 3, dtype=torch.bool))
    with torch.no_grad():
        again = model(_swarm(1, 3), torch.ones(1, 3, dtype=torch.bool))
    torch.testing.assert_close(out, again)
