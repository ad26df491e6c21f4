"""Detector weights: safetensors with the architecture config and provenance (:mod:`sctmot.io.weights`).

No pickles: :func:`load_detector` rebuilds the model from the config stored in the file's metadata
(kind ``detector``) and loads tensors only; ``info`` carries the provenance (training command, data, stages).

Example:
    >>> import tempfile, pathlib
    >>> from sctmot.models.detector.model import Detector, DetectorConfig
    >>> m = Detector(DetectorConfig.preset("nano"))
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "d.safetensors"
    >>> save_detector(m, p, {"note": "doc"})
    >>> load_detector(p).cfg == m.cfg
    True
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sctmot.config import from_dict, to_dict
from sctmot.errors import SctmotError
from sctmot.io.weights import bundled_weights, load_weights, save_weights
from sctmot.models.detector.model import Detector, DetectorConfig

KIND = "detector"


def save_detector(
    model: Detector, path: str | Path, info: dict[str, Any] | None = None, base: str | None = None
) -> None:
    """Write ``model``'s state dict, config and ``info`` (provenance) as one safetensors file; with ``base`` (a
    detector weights name: bundled, or a file beside ``path``) only the tensors that differ from the base's
    (:func:`sctmot.io.weights.save_weights`): a fusion trained inside a frozen detector is then the fusion's
    tensors alone, and loading it needs that base unchanged."""
    save_weights(path, model.state_dict(), KIND, to_dict(model.cfg), info, base=base)


def load_detector(name_or_path: str | Path, **overrides: Any) -> Detector:
    """Rebuild a :class:`Detector` from a safetensors file (a path or a bundled name).

    ``overrides`` change config fields, e.g. ``conf_thresh`` or ``input_size``; a ``None`` override keeps the
    stored value (so a CLI option left unset can be passed through). ``fusion`` (with ``fusion_kwargs``) swaps the
    fusion hook: the file's fusion weights are dropped and the new module starts as initialised (TG-STFF: the
    identity until trained, the start of stage 3).
    """
    overrides = {k: v for k, v in overrides.items() if v is not None}
    w = load_weights(name_or_path, kinds=(KIND,))
    swapped = overrides.get("fusion", w.config.get("fusion", "identity")) != w.config.get("fusion", "identity")
    stored = {**w.config, **({"fusion_kwargs": {}} if swapped else {})}  # the file's settings were its module's
    try:
        cfg = from_dict(DetectorConfig, {**stored, **overrides}, str(w.path))
    except SctmotError as exc:  # DetectorConfig's own checks name no file
        message = str(exc)
        raise SctmotError(message if message.startswith(str(w.path)) else f"{w.path}: {message}") from None
    model = Detector(cfg)
    tensors = w.tensors
    if swapped:  # another fusion module than the file's: its own weights go, the new one starts as initialised
        tensors = {k: v for k, v in tensors.items() if not k.startswith("fusion.")}
    try:
        missing, unexpected = model.load_state_dict(tensors, strict=False)
    except RuntimeError as exc:  # a tensor of another shape than the stored config builds
        last = str(exc).strip().splitlines()[-1].strip()
        raise SctmotError(f"{w.path}: weights do not match the config ({last})") from None
    if swapped:
        missing = [k for k in missing if not k.startswith("fusion.")]
    if missing or unexpected:
        raise SctmotError(
            f"{w.path}: weights do not match the config (missing {missing[:3]}, unexpected {unexpected[:3]})"
        )
    return model.eval()


def trained_fusion(weights: str | Path, fusion: str | None) -> str | Path:
    """The weights to load for ``weights`` with the ``fusion`` hook: the bundled ``<weights>-<fusion>`` file when
    ``weights`` is a bundled name and that file exists (the fusion trained in that detector by stage 3), else
    ``weights`` itself (the module then starts as initialised: the identity for TG-STFF and IMA). No fusion
    (``none``, ``identity``) is ``weights`` itself: the stage-3 control ``<weights>-identity`` is an ablation row,
    not the default detector.

    Example:
        >>> trained_fusion("detector-nano-synthswarm", "tgstff")
        'detector-nano-synthswarm-tgstff'
        >>> trained_fusion("detector-nano-synthswarm", "none")
        'detector-nano-synthswarm'
    """
    if fusion in (None, "none", "identity"):
        return weights
    return stage3_variants(weights).get(fusion, weights)


#: The stage-3 variants a bundled detector may have, in ablation order: the control (the head fine-tuned on the
#: stage-3 clips with no fusion), then the fusions.
STAGE3 = ("identity", "ima", "tgstff")


def stage3_variants(weights: str | Path) -> dict[str, str]:
    """The bundled ``<weights>-<name>`` files of :data:`STAGE3` that exist, ``{name: file name}`` (none for a path).

    Example:
        >>> list(stage3_variants("detector-nano-synthswarm"))
        ['identity', 'ima', 'tgstff']
    """
    name = str(weights)
    if Path(name).parent != Path(".") or Path(name).is_file():
        return {}
    stem = name.removesuffix(".safetensors")
    return {n: f"{stem}-{n}" for n in STAGE3 if bundled_weights(f"{stem}-{n}").is_file()}
