"""``sctmot train detector``: pre-train the YOLOX-style detector with L_det on MOT sequences with images."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import click

from sctmot.cli.options import PathArg, check_train_device, check_train_output, split_option


@click.command("detector")
@click.option(
    "--data", required=True, help="Comma-separated dataset roots of MOTChallenge sequences with img1/ and gt/."
)
@split_option("Named split applied to every root (uavswarm-train keeps the validation sequences out).")
@click.option(
    "--preset",
    "--config",
    "preset",
    default="nano",
    show_default=True,
    help="nano | tiny | s (configs/detector-<name>.yaml) or a YAML file with model:/train: sections "
    "(--config: the other trainers' name for it).",
)
@click.option("--out", required=True, type=PathArg(path_type=Path), help="Output weights (.safetensors).")
@click.option("--iters", type=click.IntRange(min=1), default=None, help="Override the preset's step count.")
@click.option("--batch-size", type=click.IntRange(min=1), default=None, help="Images per step per process.")
@click.option("--lr", type=float, default=None, help="Override the preset's learning rate.")
@click.option("--optimizer", type=click.Choice(["sgd", "adamw"]), default=None, help="Override the optimiser.")
@click.option(
    "--l1-weight",
    type=click.FloatRange(min=0.0),
    default=None,
    help="Add YOLOX's L1 box term with this weight (default 0: the paper's loss); for a last fine-tuning stage.",
)
@click.option(
    "--threads",
    type=click.IntRange(0, 1024),
    default=1,
    show_default=True,
    help="torch CPU threads per process (0: torch default).",
)
@click.option("--ckpt-every", type=float, default=None, help="Seconds between checkpoints (OUT.ckpt).")
@click.option("--seed", type=int, default=None)
@click.option(
    "--device",
    default="auto",
    show_default=True,
    callback=check_train_device,
    help="auto (CUDA when torch sees a device, else the CPU), cpu or cuda (each torchrun process takes the "
    "GPU of its local rank).",
)
@click.option("--resume", is_flag=True, help="Continue from OUT.ckpt when it exists.")
@click.option(
    "--init",
    default=None,
    help="Start from these weights (a .safetensors path or a bundled name, same architecture) to fine-tune.",
)
def train_detector(
    data: str,
    split: str,
    preset: str,
    out: Path,
    iters: int | None,
    batch_size: int | None,
    lr: float | None,
    optimizer: str | None,
    l1_weight: float | None,
    threads: int,
    ckpt_every: float | None,
    seed: int | None,
    device: str,
    resume: bool,
    init: str | None,
) -> None:
    """Train the detector (L_det = 5 L_reg + L_obj + L_cls, SimOTA) and write EMA weights to OUT.

    Works under torchrun for data-parallel training (gloo on CPU, NCCL on GPU); AMP is used on CUDA.
    A checkpoint OUT.ckpt is written every --ckpt-every seconds and at the end (also the current
    EMA weights to OUT), so an interrupted run continues with --resume; it holds the random states
    too, so on CPU the resumed run ends with the weights of a run never stopped.

    Example: sctmot train detector --data data/synthswarm/train --preset nano
    --out src/sctmot/weights/detector-nano-synthswarm.safetensors
    """
    from sctmot.io.splits import discover_roots, with_images
    from sctmot.train.detector import load_detector_preset
    from sctmot.train.detector import train_detector as run

    cfg = load_detector_preset(
        preset,
        {
            "iters": iters,
            "batch_size": batch_size,
            "lr": lr,
            "optimizer": optimizer,
            "l1_weight": l1_weight,
            "threads": threads,
            "ckpt_every_s": ckpt_every,
            "seed": seed,
        },
    )
    seqs = with_images(discover_roots(data, split), "the detector trains on frames")
    check_train_output(out, inputs=seqs, weights=(init,))
    info = {
        "command": "sctmot " + shlex.join(sys.argv[1:]) if sys.argv else "",
        "data": data,
        "split": split,
        "sequences": len(seqs),
        "init": init,
    }
    logs = run(cfg, seqs, out, resume=resume, device=device, info=info, init=init)
    if logs:
        click.echo(f"wrote {out}  last losses: " + ", ".join(f"{k}={v:.4g}" for k, v in logs.items()))
