"""Detector weights as safetensors with the architecture config in the file's metadata.

No pickles: :func:`load_detector` rebuilds the model from the JSON config stored in the
safetensors header and loads tensors only. A sidecar ``<name>.json`` (written next to the
weights) carries the same config plus provenance (training command, data, iterations).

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

import json
from pathlib import Path
from typing import Any

from safetensors import SafetensorError
from safetensors.torch import load_file, safe_open, save_file

from sctmot.config import from_dict, to_dict
from sctmot.errors import SctmotError
from sctmot.io.weights import resolve_weights
from sctmot.models.detector.model import Detector, DetectorConfig


def save_detector(model: Detector, path: str | Path, info: dict[str, Any] | None = None) -> None:
    """Write ``model``'s state dict and config (plus ``info`` in the sidecar JSON)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cfg = to_dict(model.cfg)
    state = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
    save_file(state, str(path), metadata={"format": "sctmot-detector", "config": json.dumps(cfg)})
    path.with_suffix(".json").write_text(json.dumps({"config": cfg, **(info or {})}, indent=2) + "\n")


def load_detector(name_or_path: str | Path, **overrides: Any) -> Detector:
    """Rebuild a :class:`Detector` from a safetensors file.

    ``overrides`` change config fields, e.g. ``conf_thresh`` or ``input_size``; a ``None`` override keeps the
    stored value (so a CLI option left unset can be passed through).
    """
    overrides = {k: v for k, v in overrides.items() if v is not None}
    path = resolve_weights(name_or_path)
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
        state = load_file(str(path))
    except (SafetensorError, OSError) as exc:
        raise SctmotError(f"{path}: not a readable safetensors file ({exc})") from None
    if meta.get("format") != "sctmot-detector":
        raise SctmotError(f"{path}: not an sctmot detector weights file (metadata format={meta.get('format')!r})")
    cfg = from_dict(DetectorConfig, {**json.loads(meta["config"]), **overrides}, str(path))
    model = Detector(cfg)
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise SctmotError(
            f"{path}: weights do not match the config (missing {missing[:3]}, unexpected {unexpected[:3]})"
        )
    return model.eval()
