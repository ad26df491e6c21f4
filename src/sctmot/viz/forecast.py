"""Forecast figure in the style of the paper's Fig. 6: history, ground truth and forecasts as arrows."""

from __future__ import annotations

from collections.abc import Sequence as SequenceABC
from pathlib import Path

from sctmot.errors import SctmotError
from sctmot.eval.forecast import predict_groups
from sctmot.io import Sequence
from sctmot.motion.base import MotionPredictor
from sctmot.motion.windows import extract_windows


def plot_forecast(
    seqs: SequenceABC[Sequence],
    predictors: dict[str, MotionPredictor],
    out: str | Path,
    history: int = 8,
    horizon: int = 12,
    seq_name: str | None = None,
    frame: int | None = None,
) -> tuple[str, int]:
    """Draw one window group of sequence ``seq_name`` (default: the first of ``seqs``) and write a PNG.

    Returns ``(sequence name, plotted target frame t)``; ``frame`` picks the window group (default: the most
    crowded one).

    The frame image is the background when the sequence has images; otherwise a blank canvas of
    the image size. History: grey polylines; ground truth: red arrow from the last observed centre
    to the centre at t+P-1; each predictor: an arrow to its forecast at t+P-1 and its path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    seq = next((s for s in seqs if s.name == seq_name), None) if seq_name else seqs[0]
    if seq is None:
        raise SctmotError(f"--plot-seq {seq_name!r} is not among the selected sequences")
    groups = extract_windows(seq.load_gt(), seq.info, history, horizon)
    if not groups:
        raise SctmotError(f"{seq.name}: no window with {history}+{horizon} consecutive observed frames")
    if frame is None:
        g = max(groups, key=lambda x: int(x.target_mask.sum()))
    else:
        g = next((x for x in groups if x.frame == frame), None)
        if g is None:
            raise SctmotError(f"{seq.name}: frame {frame} starts no forecast window")
    w, h = g.image_size
    fig, ax = plt.subplots(figsize=(10, 10 * h / w))
    img_path = seq.image_path(g.frame) if seq.has_images else None
    if img_path is not None and img_path.is_file():
        import cv2

        ax.imshow(cv2.cvtColor(cv2.imread(str(img_path)), cv2.COLOR_BGR2RGB))
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    palette = [plt.get_cmap("tab10")(i) for i in (0, 1, 2, 4, 5, 6, 8, 9)]  # red (3) is the ground truth
    sel = g.target_mask
    last = g.positions[sel, -1]
    for p in g.positions[sel]:
        ax.plot(p[:, 0], p[:, 1], color="0.5", lw=1)
    series = [("ground truth", g.target[sel], "red")]
    for k, (name, pred) in enumerate(predictors.items()):
        series.append((name, predict_groups(pred, [g])[0][sel], palette[k % len(palette)]))
    for name, fut, col in series:
        for s, f in zip(last, fut, strict=True):
            ax.plot(f[:, 0], f[:, 1], color=col, lw=0.8, alpha=0.6)
            ax.annotate("", xy=f[-1], xytext=s, arrowprops={"arrowstyle": "->", "color": col, "lw": 1.2})
        ax.plot([], [], color=col, label=name)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{seq.name}  t={g.frame}  T={history} P={horizon}")
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return seq.name, g.frame
