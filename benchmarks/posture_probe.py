"""Does the appearance embedding E carry the posture cue? A linear probe from E to the motion a forecast misses.

The paper's argument for feeding E into SMTP is that a UAV's posture (its tilt) foretells its motion; SynthSwarm
renders each multirotor tilted toward its acceleration. SMTP trained with E forecasts no better than with E = 0
(BENCHMARKS.md, "#19 SMTP E"), which leaves two readings: the rendered tilt at 8-32 px is too weak a cue, or the
embedding (trained for identity by L_asso) drops it. This probe separates them.

For every visible gt box at frame t whose identity is visible at t-1, t+1 and t+k, the target is what a
constant-velocity forecast misses, ``r = c(t+k) - c(t) - k (c(t) - c(t-1))`` (box centres), minus the mean ``r`` of
the frame's other boxes (the camera's and the swarm's shared motion), in box heights. Ridge regressions predict it
from:

- ``oracle acceleration``: ``c(t+1) - 2 c(t) + c(t-1)`` (same frame-mean removal, in box heights): the
  instantaneous acceleration a perfect posture reading would give (it looks one frame ahead: an upper bound);
- ``E (trained)``: the bundled (or ``--appearance``) branch's part embeddings of the box, concatenated;
- ``E (untrained)``: the same branch at its initialisation (seed 0);
- ``crop pixels``: the branch's input crop itself, flattened (what any linear read of the pixels can get).

Each feature set gets two probes fitted on ``--fit``: a ridge regression (strength picked by 2-fold
cross-validation over its sequences) and a two-layer MLP (stopped on its odd sequences); the crops also get the
appearance branch's own network, trained from scratch to regress the target (``cnn``). Scored on ``--score``:
R^2 of the 2-D target, overall and by box height. A probe near the oracle means E carries the cue; a probe near zero
with the pixels above it means the embedding drops a cue the pixels hold; all near zero means the pixels hold none
that these probes find.

Usage:
    python benchmarks/posture_probe.py --fit data/synthswarm/train --score data/synthswarm/test [--horizon 6]
        [--every 3] [--appearance appearance-synthswarm] [--json runs/bench/posture_probe.json]
"""

from __future__ import annotations

import argparse
import platform
from datetime import datetime, timezone

import cv2
import numpy as np
import torch
from tqdm import tqdm

from sctmot.io.mot import discover_sequences
from sctmot.io.report import Column, format_table, write_json
from sctmot.models.appearance import AppearanceBranch, crop_boxes, load_appearance

SIZE_BINS = ((0, 8), (8, 16), (16, 32), (32, 1e9))
ALPHAS = tuple(10.0**k for k in range(-2, 7))


def samples(root: str, horizon: int, every: int, branches: dict[str, AppearanceBranch]) -> dict[str, np.ndarray]:
    """Targets, features, box heights and sequence index of every usable gt box of ``root``'s sequences."""
    out: dict[str, list] = {k: [] for k in ("target", "oracle", "height", "seq", *branches, "pixels")}
    seqs = [s for s in discover_sequences(root) if s.has_images]
    for si, seq in enumerate(tqdm(seqs, desc=f"probe {root}", unit="seq")):
        gt = seq.load_gt()
        keep = gt.vis > 0
        centre = {}
        box = {}
        for f, i, b in zip(gt.frame[keep], gt.ids[keep], gt.boxes[keep], strict=True):
            centre[(int(f), int(i))] = b[:2] + b[2:] / 2
            box[(int(f), int(i))] = b
        frames = sorted({int(f) for f in gt.frame[keep]})
        for t in frames[1::every]:
            ids = [
                int(i)
                for i in gt.ids[keep][gt.frame[keep] == t]
                if all((t + d, int(i)) in centre for d in (-1, 1, horizon))
            ]
            if len(ids) < 2:
                continue
            c = {d: np.array([centre[(t + d, i)] for i in ids]) for d in (-1, 0, 1, horizon)}
            h = np.array([box[(t, i)][3] for i in ids])
            r = c[horizon] - c[0] - horizon * (c[0] - c[-1])
            a = c[1] - 2 * c[0] + c[-1]
            out["target"].append((r - r.mean(0)) / h[:, None])
            out["oracle"].append((a - a.mean(0)) / h[:, None])
            out["height"].append(h)
            out["seq"].append(np.full(len(ids), si))
            image = cv2.imread(str(seq.image_path(t)))
            xyxy = np.array([box[(t, i)] for i in ids]) @ np.array(
                [[1, 0, 1, 0], [0, 1, 0, 1], [0, 0, 1, 0], [0, 0, 0, 1]], float
            )
            for name, branch in branches.items():
                out[name].append(branch.embed(image, xyxy).reshape(len(ids), -1))
            first = next(iter(branches.values()))
            out["pixels"].append(crop_boxes(image, xyxy, first.config).reshape(len(ids), -1).astype(np.float32))
    return {k: np.concatenate(v) for k, v in out.items()}


def _ridge(x: np.ndarray, y: np.ndarray, alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ridge weights on standardised ``x``: ``(mean, scale, W)`` with ``W`` ``(D + 1, 2)``."""
    mu, sd = x.mean(0), x.std(0) + 1e-6
    z = np.hstack([(x - mu) / sd, np.ones((len(x), 1))])
    reg = alpha * np.eye(z.shape[1])
    reg[-1, -1] = 0.0
    return mu, sd, np.linalg.solve(z.T @ z + reg, z.T @ y)


def _predict(model: tuple[np.ndarray, np.ndarray, np.ndarray], x: np.ndarray) -> np.ndarray:
    mu, sd, w = model
    return np.hstack([(x - mu) / sd, np.ones((len(x), 1))]) @ w


def r2(y: np.ndarray, p: np.ndarray) -> float:
    """R^2 of the 2-D target (both coordinates pooled, around the target's mean)."""
    return float(1 - ((y - p) ** 2).sum() / max(((y - y.mean(0)) ** 2).sum(), 1e-12))


def fit_probe(x: np.ndarray, y: np.ndarray, seq: np.ndarray) -> tuple[tuple, float]:
    """The ridge fit on all of ``x`` with the strength of the best 2-fold (by sequence parity) R^2."""
    folds = seq % 2 == 0
    best = max(
        ALPHAS,
        key=lambda a: sum(r2(y[~m], _predict(_ridge(x[m], y[m], a), x[~m])) for m in (folds, ~folds)),
    )
    return _ridge(x, y, best), best


def fit_mlp(x: np.ndarray, y: np.ndarray, seq: np.ndarray, epochs: int = 40) -> torch.nn.Module:
    """A two-layer MLP (256 hidden, ReLU) on standardised ``x``, trained with Adam on the sequences of even index
    and stopped at its best R^2 on the odd ones (a nonlinear read: tilt is not linear in the pixels)."""
    torch.manual_seed(0)
    mu, sd = x.mean(0), x.std(0) + 1e-6
    z = torch.from_numpy(((x - mu) / sd).astype(np.float32))
    t = torch.from_numpy(y.astype(np.float32))
    tr, va = torch.from_numpy(seq % 2 == 0), torch.from_numpy(seq % 2 == 1)
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 256), torch.nn.ReLU(), torch.nn.Linear(256, 2))
    opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=1e-2)
    best, state = -np.inf, None
    for _ in range(epochs):
        for idx in torch.randperm(int(tr.sum())).split(256):
            xb, yb = z[tr][idx], t[tr][idx]
            loss = ((net(xb) - yb) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        with torch.no_grad():
            score = r2(y[seq % 2 == 1], net(z[va]).numpy())
        if score > best:
            best, state = score, {k: v.clone() for k, v in net.state_dict().items()}
    net.load_state_dict(state)
    net.mu, net.sd = mu, sd
    return net


def fit_cnn(crops: np.ndarray, y: np.ndarray, seq: np.ndarray, config, epochs: int = 8) -> torch.nn.Module:
    """The appearance branch's own architecture (fresh, seed 0) with a linear head on its concatenated part vectors,
    trained to regress ``y`` from the ``(N, crop * crop * 3)`` uint8 crops (even sequences; the epoch with the best
    R^2 on the odd ones is kept): whether a network of E's shape *can* read the cue from these pixels."""
    from sctmot.models.appearance import crops_tensor

    torch.manual_seed(0)
    c = config.crop
    x = crops_tensor(crops.reshape(-1, c, c, 3))
    t = torch.from_numpy(y.astype(np.float32))
    tr, va = np.flatnonzero(seq % 2 == 0), np.flatnonzero(seq % 2 == 1)
    branch = AppearanceBranch(config)
    net = torch.nn.Sequential(branch, torch.nn.Flatten(), torch.nn.Linear(config.parts * config.dim, 2))
    opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=1e-4)
    best, state = -np.inf, None
    for _ in tqdm(range(epochs), desc="cnn probe", unit="epoch"):
        net.train()
        for idx in torch.from_numpy(tr)[torch.randperm(len(tr))].split(128):
            loss = ((net(x[idx]) - t[idx]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        net.eval()
        with torch.no_grad():
            score = r2(y[va], torch.cat([net(x[i]) for i in torch.from_numpy(va).split(1024)]).numpy())
        if score > best:
            best, state = score, {k: v.clone() for k, v in net.state_dict().items()}
    net.load_state_dict(state)
    return net.eval()


def _cnn_predict(net: torch.nn.Module, crops: np.ndarray, crop: int) -> np.ndarray:
    from sctmot.models.appearance import crops_tensor

    with torch.no_grad():
        x = crops_tensor(crops.reshape(-1, crop, crop, 3))
        return torch.cat([net(b) for b in x.split(1024)]).numpy()


def _mlp_predict(net: torch.nn.Module, x: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        return net(torch.from_numpy(((x - net.mu) / net.sd).astype(np.float32))).numpy()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fit", required=True, help="Root of sequences (images + gt) the probes are fitted on.")
    ap.add_argument("--score", required=True, help="Root of sequences the probes are scored on.")
    ap.add_argument("--horizon", type=int, default=6, help="Frames ahead of the missed motion (default 6).")
    ap.add_argument("--every", type=int, default=2, help="Use every N-th frame (default 2).")
    ap.add_argument("--appearance", default="appearance-synthswarm", help="Trained appearance weights.")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    torch.manual_seed(0)
    trained = load_appearance(args.appearance)
    untrained = AppearanceBranch(trained.config).eval()
    branches = {"E (trained)": trained, "E (untrained)": untrained}
    fit = samples(args.fit, args.horizon, args.every, branches)
    score = samples(args.score, args.horizon, args.every, branches)
    rows = []
    probes = [(n, k) for n in ("oracle", *branches, "pixels") for k in ("ridge", "mlp")] + [("pixels", "cnn")]
    for name, kind in probes:
        label = {"oracle": "oracle acceleration", "pixels": "crop pixels"}.get(name, name)
        if kind == "ridge":
            model, alpha = fit_probe(fit[name], fit["target"], fit["seq"])
            pred = _predict(model, score[name])
        elif kind == "mlp":
            alpha, pred = None, _mlp_predict(fit_mlp(fit[name], fit["target"], fit["seq"]), score[name])
        else:
            net = fit_cnn(fit[name], fit["target"], fit["seq"], trained.config)
            alpha, pred = None, _cnn_predict(net, score[name], trained.config.crop)
        row = {"features": label, "probe": kind, "dims": fit[name].shape[1], "alpha": alpha}
        row["R2"] = r2(score["target"], pred)
        for lo, hi in SIZE_BINS:
            m = (score["height"] >= lo) & (score["height"] < hi)
            key = f"R2 {lo:g}-{hi:g}" if hi < 1e9 else f"R2 >={lo:g}"
            row[key] = r2(score["target"][m], pred[m]) if m.any() else None
        rows.append(row)
    bins = [k for k in rows[0] if k.startswith("R2 ")]
    cols = [Column("features", width=20, fmt="", align="<"), Column("probe", fmt="", align="<")]
    cols += [Column("dims", fmt="d"), Column("alpha", fmt=lambda v: "-" if v is None else f"{v:g}")]
    cols += [Column("R2", "R^2", fmt=".3f")]
    cols += [Column(b, b.replace("R2", "R^2 h"), 11, lambda v: "-" if v is None else f"{v:.3f}") for b in bins]
    print(format_table(rows, cols, markdown=True))
    counts = {f"{lo:g}-{hi:g}": int(((score["height"] >= lo) & (score["height"] < hi)).sum()) for lo, hi in SIZE_BINS}
    n_fit, n_score = len(fit["target"]), len(score["target"])
    print(f"fit {n_fit} boxes ({args.fit}), scored {n_score} ({args.score}); by height {counts}")
    if args.json:
        write_json(
            args.json,
            {
                "rows": rows,
                "fit": args.fit,
                "score": args.score,
                "horizon": args.horizon,
                "every": args.every,
                "boxes": {"fit": n_fit, "score": n_score, "score_by_height": counts},
                "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                "machine": platform.platform(),
            },
        )


if __name__ == "__main__":
    main()
