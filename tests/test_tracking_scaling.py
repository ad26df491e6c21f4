"""The back-end's cost cuts of #21 change no output: M_S evaluated only on the pairs that can pass its gate, the
Hungarian's unmatched lists without ``setdiff1d``, SMTP's fold cache without a walk over the module tree."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

import sctmot.tracking.similarity as similarity
import sctmot.tracking.tracker as tracker_module
from _motion_helpers import tiny_smtp
from sctmot.models.smtp import SMTP
from sctmot.tracking import SCTTracker, TrackerConfig
from sctmot.tracking.association import assign
from sctmot.tracking.similarity import SpatialParams, spatial_similarity


def reference_spatial_similarity(
    predicted: np.ndarray,
    valid: np.ndarray,
    det_centers: np.ndarray,
    track_scale: np.ndarray,
    lost: np.ndarray,
    params: SpatialParams,
) -> np.ndarray:
    """M_S as written before #21: every (tracklet, age, detection) distance, then the gate."""
    k, n = predicted.shape[0], det_centers.shape[0]
    if k == 0 or n == 0:
        return np.zeros((k, n))
    scale = np.maximum(track_scale, params.min_size)[:, None, None]
    diff = predicted[:, :, None, :] - det_centers[None, None, :, :]
    dist = np.sqrt((diff**2).sum(-1)) / scale
    sigma = params.sigma * (1.0 + params.lost_growth * lost)[:, None, None]
    weights = np.where(valid, params.recency ** np.arange(valid.shape[1]), 0.0)
    weights = weights / np.maximum(weights.sum(1, keepdims=True), 1e-12)
    sim = np.einsum("ka,kan->kn", weights, np.exp(-0.5 * (dist / sigma) ** 2))
    mean_dist = np.einsum("ka,kan->kn", weights, dist)
    return np.where(mean_dist <= params.gate * sigma[:, :, 0], sim, 0.0)


def _random_case(rng: np.random.Generator) -> tuple:
    k, n, a = int(rng.integers(0, 70)), int(rng.integers(0, 70)), int(rng.integers(1, 17))
    span = float(rng.choice([50, 300, 2000]))
    centre = rng.uniform(0, span, (k, 1, 2))
    predicted = centre + rng.normal(0, float(rng.choice([0.5, 5, 40])), (k, a, 2))
    valid = rng.random((k, a)) < rng.uniform(0.2, 1)
    dets = rng.uniform(0, span, (n, 2))
    if k and n and rng.random() < 0.6:  # detections near the tracklets: many pairs inside the gate
        dets = centre[rng.integers(0, k, n), 0] + rng.normal(0, float(rng.choice([1, 10, 40])), (n, 2))
    params = SpatialParams(
        sigma=float(rng.uniform(0.2, 2)), gate=float(rng.uniform(0.5, 5)), recency=float(rng.uniform(0.1, 1))
    )
    return predicted, valid, dets, rng.uniform(1, 40, k), rng.integers(0, 50, k).astype(float), params


def test_spatial_similarity_matches_the_dense_formula(monkeypatch):
    """Kept pairs within 1e-12 of the dense formula (in practice to the last bit but for a few 1e-16), every pair
    the dense formula gates out exactly 0; the all-pairs and the candidate paths give the same bits."""
    rng = np.random.default_rng(21)
    kept = 0
    for _ in range(600):
        case = _random_case(rng)
        want = reference_spatial_similarity(*case)
        got = {}
        for limit in (0, similarity._ALL_PAIRS, 10**9):
            monkeypatch.setattr(similarity, "_ALL_PAIRS", limit)
            got[limit] = spatial_similarity(*case)
        for value in got.values():
            assert value.shape == want.shape
            np.testing.assert_array_equal(value == 0, want == 0)
            np.testing.assert_allclose(value, want, rtol=0, atol=1e-12)
            np.testing.assert_array_equal(value, got[0])
        kept += int((want > 0).sum())
    assert kept > 100_000  # the cases do exercise the gate


def test_spatial_similarity_with_non_finite_predictions():
    """A tracklet whose window holds a non-finite prediction (valid or not) has a row of zeros, as before."""
    rng = np.random.default_rng(3)
    predicted = rng.uniform(0, 100, (30, 12, 2))
    valid = np.ones((30, 12), bool)
    valid[5:10, 6:] = False
    predicted[2, 3, 0], predicted[7, 8, 1], predicted[11, 0, 0] = np.nan, np.inf, -np.inf
    dets = rng.uniform(0, 100, (40, 2))
    args = (predicted, valid, dets, np.full(30, 20.0), np.zeros(30), SpatialParams(gate=10.0))
    with np.errstate(invalid="ignore", over="ignore"):
        want = reference_spatial_similarity(*args)
        got = spatial_similarity(*args)
    np.testing.assert_array_equal(got, want)
    assert (got[[2, 7, 11]] == 0).all() and (got > 0).sum() > 500


def test_spatial_similarity_with_weights_below_the_normalisation_floor():
    """With only old predictions of a small recency valid, the weights sum to far less than 1 (the formula's 1e-12
    floor) and the gate reaches far: the candidate search must reach as far."""
    rng = np.random.default_rng(4)
    predicted = rng.uniform(0, 500, (20, 16, 2))
    valid = np.zeros((20, 16), bool)
    valid[:, 15] = True
    args = (predicted, valid, rng.uniform(0, 500, (30, 2)), np.full(20, 5.0), np.zeros(20))
    params = SpatialParams(recency=0.1)
    want = reference_spatial_similarity(*args, params)
    assert (want > 0).sum() > 50
    np.testing.assert_allclose(spatial_similarity(*args, params), want, rtol=0, atol=1e-12)


def test_gate_candidates_cover_every_pair_that_passes():
    rng = np.random.default_rng(5)
    for _ in range(200):
        predicted, valid, dets, scale, lost, params = _random_case(rng)
        if not len(predicted) or not len(dets):
            continue
        want = reference_spatial_similarity(predicted, valid, dets, scale, lost, params) > 0
        w = np.where(valid, params.recency ** np.arange(valid.shape[1]), 0.0)
        w = w / np.maximum(w.sum(1, keepdims=True), 1e-12)
        sigma = params.sigma * (1 + params.lost_growth * lost)
        radius = params.gate * sigma * np.maximum(scale, params.min_size)
        rows, cols = similarity.gate_candidates(predicted, w, dets, radius)
        found = np.zeros_like(want)
        found[rows, cols] = True
        assert not (want & ~found).any()
        assert len(set(zip(rows.tolist(), cols.tolist(), strict=True))) == len(rows)  # no pair twice


def test_assign_unmatched_lists_are_the_set_differences():
    rng = np.random.default_rng(8)
    for _ in range(100):
        k, n = int(rng.integers(0, 12)), int(rng.integers(0, 12))
        sim = np.where(rng.random((k, n)) < 0.4, rng.random((k, n)), 0.0)
        matches, ut, ud = assign(sim, 0.2)
        np.testing.assert_array_equal(ut, np.setdiff1d(np.arange(k), matches[:, 0]))
        np.testing.assert_array_equal(ud, np.setdiff1d(np.arange(n), matches[:, 1]))
        assert ut.dtype == ud.dtype == np.int64


# ----------------------------------------------------------------------------- whole tracker, old vs new M_S
def _swarm(n: int, frames: int, seed: int, size=(1920, 1080), groups: int | None = None) -> list[np.ndarray]:
    """Groups of UAVs on smooth paths with detector jitter, 5 % misses, some low scores and false positives."""
    rng = np.random.default_rng(seed)
    w, h = size
    g = groups or max(1, n // 10)
    member = rng.integers(0, g, n)
    g_pos, g_vel = rng.uniform((200, 200), (w - 200, h - 200), (g, 2)), rng.normal(0, 4.0, (g, 2))
    offset, box = rng.normal(0, 45.0, (n, 2)), rng.uniform(10.0, 36.0, n)
    out = []
    for _ in range(frames):
        g_vel = 0.97 * g_vel + rng.normal(0, 0.35, (g, 2))
        g_pos = g_pos + g_vel
        g_vel = np.where((g_pos < 160) | (g_pos > np.array([w, h]) - 160), -g_vel, g_vel)
        offset = 0.995 * offset + rng.normal(0, 0.6, (n, 2))
        hit = rng.random(n) > 0.05
        c = (g_pos[member] + offset)[hit] + rng.normal(0, 0.05, (hit.sum(), 2)) * box[hit, None]
        s = box[hit, None] * rng.uniform(0.95, 1.05, (hit.sum(), 2))
        score = np.where(rng.random(hit.sum()) < 0.1, rng.uniform(0.15, 0.5, hit.sum()), 0.9)
        fp = rng.poisson(0.02 * n + 0.1)
        c, s = np.vstack([c, rng.uniform(0, (w, h), (fp, 2))]), np.vstack([s, np.full((fp, 2), 20.0)])
        out.append(np.column_stack([c - s / 2, c + s / 2, np.concatenate([score, rng.uniform(0.15, 0.75, fp)])]))
    return out


def _crossing(n: int, frames: int, seed: int) -> list[np.ndarray]:
    """Two tight rows of ``n`` UAVs flying through each other (spacing about two box sizes, inside the gate)."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames, dtype=np.float64)[:, None]
    x = np.concatenate([100 + 6 * t + 30 * np.arange(n), 1200 - 6 * t + 30 * np.arange(n)], 1)  # (F, 2n)
    y = 500 + 15 * np.sin(0.05 * t + np.arange(2 * n)) + np.r_[np.zeros(n), np.full(n, 12.0)]
    out = []
    for f in range(frames):
        hit = rng.random(2 * n) > 0.05
        c = np.stack([x[f], y[f]], 1)[hit] + rng.normal(0, 0.8, (hit.sum(), 2))
        out.append(np.column_stack([c - 7, c + 7, rng.uniform(0.3, 0.95, hit.sum())]))
    return out


def _track(frames: list[np.ndarray], config: TrackerConfig) -> list[np.ndarray]:
    trk = SCTTracker(config, (1920, 1080))
    return [trk.update(d) for d in frames]


@pytest.mark.parametrize(
    "scene, predictor",
    [
        (lambda: _swarm(200, 60, seed=1), "kalman"),
        (lambda: _crossing(20, 110, seed=2), "smtp"),
        (lambda: _swarm(60, 80, seed=3, groups=2), "smtp"),
    ],
    ids=["swarm200", "crossing40", "dense-groups60"],
)
def test_tracker_outputs_unchanged_by_the_candidate_search(monkeypatch, scene, predictor):
    frames = scene()
    config = TrackerConfig(predictor=predictor)
    ambiguous = []

    def reference(*args):
        m_s = reference_spatial_similarity(*args)
        ambiguous.append(int(((m_s > 0).sum(0) > 1).sum()))  # detections inside two tracklets' gates
        return m_s

    new = _track(frames, config)
    monkeypatch.setattr(tracker_module, "spatial_similarity", reference)
    old = _track(frames, config)
    assert sum(len(o) for o in old) > 0.5 * sum(len(d) for d in frames)
    assert sum(ambiguous) > 20  # the scene does put detections in several gates
    for a, b in zip(new, old, strict=True):
        np.testing.assert_array_equal(a, b)


# ----------------------------------------------------------------------------- SMTP's fold cache
def _count_builds(model: SMTP, monkeypatch) -> list[int]:
    builds = [0]
    build = model._build_folds

    def counted():
        builds[0] += 1
        return build()

    monkeypatch.setattr(model, "_build_folds", counted)
    return builds


def _inputs(n: int = 4) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(1)
    pos = torch.rand(1, n, 1, 2, generator=g) * 0.6 + 0.2 + 0.01 * torch.arange(8.0)[:, None]
    return pos, torch.ones(1, n, dtype=torch.bool)


def test_fold_cache_is_reused_and_follows_new_parameters_and_layers(monkeypatch):
    torch.manual_seed(0)
    model = SMTP(tiny_smtp()).eval()
    torch.nn.init.normal_(model.decoder[-1].weight, std=0.5)
    builds = _count_builds(model, monkeypatch)
    pos, mask = _inputs()
    with torch.inference_mode():
        first = model(pos, mask)
        for _ in range(3):
            torch.testing.assert_close(model(pos, mask), first, rtol=0, atol=0)
    assert builds[0] == 1
    model.w_c.weight = torch.nn.Parameter(model.w_c.weight.detach() * 2)  # a new Parameter object
    with torch.inference_mode():
        second = model(pos, mask)
    assert builds[0] == 2 and not torch.allclose(first, second)
    f = model.config.f
    model.w_fuse = torch.nn.Linear(2 * f, f)  # a new layer
    with torch.inference_mode():
        third = model(pos, mask)
    assert builds[0] == 3 and not torch.allclose(second, third)
    state = {k: v.clone() for k, v in SMTP(tiny_smtp()).state_dict().items()}
    model.load_state_dict(state, assign=True)
    with torch.inference_mode():
        fourth = model(pos, mask)
    assert builds[0] == 4 and not torch.allclose(third, fourth)
    with torch.no_grad():  # a fresh build of the folds gives the cached forward's values
        model._fold_cache = None
        torch.testing.assert_close(model(pos, mask), fourth, rtol=0, atol=0)


def test_fold_cache_of_a_deep_copy_is_its_own(monkeypatch):
    torch.manual_seed(0)
    model = SMTP(tiny_smtp()).eval()
    torch.nn.init.normal_(model.decoder[-1].weight, std=0.5)
    pos, mask = _inputs()
    with torch.inference_mode():
        before = model(pos, mask)
    twin = copy.deepcopy(model)
    with torch.no_grad():
        twin.w_ne_fuse.weight.add_(0.5)
    with torch.inference_mode():
        changed, same = twin(pos, mask), model(pos, mask)
    torch.testing.assert_close(same, before, rtol=0, atol=0)
    assert not torch.allclose(changed, before)
