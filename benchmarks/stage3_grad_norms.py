"""Stage-3 gradient norms per step with TG-STFF's attention on PyTorch's default CPU kernel or its math kernel.

Resumes a ``sctmot train fusion`` checkpoint (``--ckpt``, copied first: the run itself writes nothing) for one epoch
of the recipe and prints the clipped-before gradient norm of every step whose number is in ``--show``, then stops
before the epoch's validation. ``--kernel default`` lets PyTorch pick TG-STFF's training attention kernel (as
TG-STFF trained before session 20);
``--kernel math`` is what training runs now. Both runs start from the same weights and draw the same clips, so
their first steps agree and later ones drift apart by rounding.

Usage:
    python benchmarks/stage3_grad_norms.py --ckpt runs/s20/diag/d.safetensors.ckpt --kernel default \\
        --data data/synthswarm/train,data/replay-train --val data/synthswarm/val --cache-dir runs/fusion/cache \\
        [--show 1-12,285-300] [--json runs/bench/stage3_grad_norms-default.json]
"""

from __future__ import annotations

import argparse
import contextlib
import math
import shutil
import tempfile
from pathlib import Path


def steps(spec: str) -> set[int]:
    """``"1-12,290"`` -> {1, ..., 12, 290}."""
    out: set[int] = set()
    for part in spec.split(","):
        lo, _, hi = part.partition("-")
        out |= set(range(int(lo), int(hi or lo) + 1))
    return out


class Stop(Exception):
    pass


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ckpt", required=True, help="A train-fusion checkpoint (OUT.ckpt) to resume from.")
    ap.add_argument("--kernel", choices=["default", "math"], required=True)
    ap.add_argument("--data", required=True, help="Comma-separated training roots, as the run had them.")
    ap.add_argument("--val", required=True)
    ap.add_argument("--cache-dir", default="")
    ap.add_argument("--config", default="train-fusion")
    ap.add_argument("--show", default="1-12,285-300")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    import torch

    import sctmot.models.fusion.tgstff as tgstff
    from sctmot.io.mot import discover_sequences
    from sctmot.io.report import write_json
    from sctmot.train import fusion as stage3

    if args.kernel == "default":  # TG-STFF's training attention without its math-kernel block
        tgstff.sdpa_kernel = lambda *_: contextlib.nullcontext()
    cfg = stage3.recipe_config(args.config, {"cache_dir": args.cache_dir, "threads": args.threads})
    show, last = steps(args.show), max(steps(args.show))
    norms: list[dict[str, float]] = []
    count = [0]
    real_clip = torch.nn.utils.clip_grad_norm_

    def clip(params, max_norm, *a, **k):
        n = real_clip(params, max_norm, *a, **k)
        count[0] += 1
        if count[0] in show:
            norms.append({"step": count[0], "norm": float(n)})
            print(f"step {count[0]:4d}  gradient norm {float(n):.6g}", flush=True)
        if count[0] >= last:
            raise Stop
        return n

    torch.nn.utils.clip_grad_norm_ = clip
    seqs = [s for root in args.data.split(",") for s in discover_sequences(root)]
    val = [s for root in args.val.split(",") for s in discover_sequences(root)]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "d.safetensors"
        shutil.copy(args.ckpt, stage3.checkpoint_path(out))
        try:
            stage3.train_fusion(seqs, out, cfg, val_seqs=val, resume=True, progress=False, log=print)
        except Stop:
            pass
    finite = [r["norm"] for r in norms if math.isfinite(r["norm"])]
    print(f"{args.kernel}: {len(norms)} steps shown, largest finite norm {max(finite, default=math.nan):.6g}, "
          f"non-finite {len(norms) - len(finite)}")  # fmt: skip
    if args.json:
        write_json(args.json, {"kernel": args.kernel, "ckpt": args.ckpt, "norms": norms})


if __name__ == "__main__":
    main()
