"""onnxruntime back-ends for sctmot's models: sessions, the export cache, a motion predictor and an embedder.

``backend="onnxruntime"`` (``sctmot track --backend onnxruntime``) runs the detector, SMTP and the appearance
branch through onnxruntime instead of PyTorch eager. Each model is exported once per weights file
(:func:`cached_export`: keyed by the file's bytes, the export settings and the sctmot version, kept under
``$SCTMOT_CACHE`` or ``~/.cache/sctmot``) and reused by later runs. Sessions use ``threads`` intra-op threads
(default 1, as the PyTorch paths: small per-frame batches lose more to a busy second core than they gain from
it) and one inter-op thread.

Example (needs the ``export`` extra)::

    pred = OnnxPredictor(cached_export("smtp"))
    pred.predict(positions, mask, (1920, 1080))  # (B, N, P, 2) px, as LearnedPredictor.predict
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from sctmot.errors import SctmotError
from sctmot.motion.base import MotionPredictor
from sctmot.threads import ort_session_options

__all__ = [
    "BACKENDS",
    "OnnxAppearance",
    "OnnxPredictor",
    "cache_dir",
    "cached_export",
    "check_backend",
    "detector_on_onnx",
    "fused_module",
    "onnx_appearance",
    "onnx_detector",
    "onnx_predictor",
    "onnx_session",
    "resolve_backend",
    "uses_onnx",
]

#: The ways a model can run: ``auto`` (the default: onnxruntime when the ``export`` extra is installed, else
#: PyTorch), PyTorch eager, or its ONNX export through onnxruntime.
BACKENDS = ("auto", "torch", "onnxruntime")


def cache_dir() -> Path:
    """Where exported models are kept: ``$SCTMOT_CACHE/onnx`` or ``~/.cache/sctmot/onnx``; one error naming the
    variable when that place cannot be a folder (``SCTMOT_CACHE`` set to a file)."""
    env = os.environ.get("SCTMOT_CACHE")
    root = Path(env).expanduser() if env else Path.home() / ".cache" / "sctmot"  # `~/x`: the shell did not expand it
    for place in (root, root / "onnx"):
        if place.exists() and not place.is_dir():
            raise SctmotError(f"{_cache_name(env, root)}: {place} is a file, where the export cache keeps its "
                              "folder; set SCTMOT_CACHE to a folder")  # fmt: skip
    return root / "onnx"


def _cache_name(env: str | None, root: Path) -> str:
    return f"SCTMOT_CACHE={env}" if env else str(root)


def _writable_cache(folder: Path) -> None:
    """Create the export cache ``folder`` and check it takes files, before an export's note and work; one error
    naming ``SCTMOT_CACHE`` otherwise."""
    env = os.environ.get("SCTMOT_CACHE")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        ok = os.access(folder, os.W_OK | os.X_OK)
        why = "not writable"
    except OSError as exc:
        ok, why = False, exc.strerror or type(exc).__name__
    if not ok:
        raise SctmotError(f"{_cache_name(env, folder.parent)}: cannot keep exported models in {folder} ({why}); set "
                          "SCTMOT_CACHE to a writable folder, or run with --backend torch")  # fmt: skip


def cached_export(weights: str | Path, input_size: tuple[int, int] | None = None, fp16: bool = False) -> Path:
    """The ONNX export of ``weights`` (a file or bundled name), written on first use and reused after.

    The key hashes the weights file's bytes, ``input_size``, ``fp16``, the sctmot version and
    :data:`~sctmot.export.onnx.EXPORT_FORMAT`, so a retrained file, a new release or a changed graph exports
    again; the file is written beside its final name and renamed into place, so an interrupted export leaves
    nothing half-written for the next run.
    """
    from sctmot import __version__
    from sctmot.export.onnx import EXPORT_FORMAT, export_onnx
    from sctmot.io.atomic import atomic_path
    from sctmot.io.weights import load_weights, resolve_weights

    path = resolve_weights(weights)
    h = hashlib.sha256(path.read_bytes())
    h.update(json.dumps([__version__, EXPORT_FORMAT, list(input_size) if input_size else None, fp16]).encode())
    out = cache_dir() / f"{path.stem}-{h.hexdigest()[:16]}.onnx"
    damaged = out.is_file() and not _loads(out)
    if damaged or not out.is_file():
        load_weights(path)  # a file that cannot be exported (damaged, NaN) is one error, before the note
        _writable_cache(out.parent)
        why = "the cached file is damaged: exporting again" if damaged else "first use only"
        print(f"note: exporting {path.name} for onnxruntime ({why}; cached in {out.parent})", file=sys.stderr)
        with atomic_path(out) as tmp:
            export_onnx(path, tmp, input_size, fp16)
    return out


def _loads(path: Path) -> bool:
    """Whether ``path`` parses as an ONNX model (a cache file cut short by a full disk or a crash does not)."""
    import onnx

    try:
        onnx.load(str(path), load_external_data=False)
    except Exception:  # protobuf's DecodeError and the like: the file is not a model
        return False
    return True


def onnx_session(path: str | Path, threads: int = 1) -> tuple[Any, dict[str, Any]]:
    """An onnxruntime CPU session of ``path`` with ``threads`` intra-op threads (0: onnxruntime's default) and
    the file's ``sctmot`` metadata; a missing, corrupt or unsupported file is one :class:`SctmotError`."""
    try:
        import onnxruntime as ort
    except ImportError:
        raise SctmotError("the onnxruntime backend needs the export extra: pip install 'sctmot[export]'") from None
    path = Path(path)
    if not path.is_file():
        raise SctmotError(f"{path}: no such ONNX file")
    try:
        session = ort.InferenceSession(str(path), ort_session_options(threads), providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own types for corrupt or unsupported graphs
        raise SctmotError(f"{path}: not a usable ONNX model ({str(exc).splitlines()[0]})") from None
    from sctmot.detectors import sctmot_metadata

    return session, sctmot_metadata(path, session.get_modelmeta().custom_metadata_map.get("sctmot", "{}"))


class OnnxPredictor(MotionPredictor):
    """A learned motion model's ONNX export (:func:`~sctmot.export.onnx.export_motion`) as a
    :class:`~sctmot.motion.base.MotionPredictor`: the same forecasts as
    :class:`~sctmot.motion.learned.LearnedPredictor` to float32 rounding.

    Args:
        path: the ``.onnx`` file.
        threads: onnxruntime intra-op threads.
    """

    fixed_history = True

    def __init__(self, path: str | Path, threads: int = 1) -> None:
        self.session, meta = onnx_session(path, threads)
        if "history" not in meta:
            raise SctmotError(f"{path}: not a motion model exported by sctmot (no history/horizon metadata)")
        self.path, self.kind = Path(path), str(meta["kind"])
        self.history, self.horizon = int(meta["history"]), int(meta["horizon"])
        self.uses_embeddings = bool(meta.get("embeddings"))
        self.min_agents, self.embed_dim = int(meta.get("min_agents", 1)), int(meta["config"].get("embed_dim", 0))
        if meta.get("output") != "displacement":  # earlier exports gave absolute forecasts: less precise
            raise SctmotError(f"{path}: exported by an earlier sctmot; export it again (sctmot export)")
        self.relative = bool(meta.get("relative"))
        self.info = {"exported": True}

    def predict(self, positions, mask, image_size, embeddings=None, sizes=None) -> np.ndarray:
        from sctmot.motion.learned import model_inputs, pixel_forecast

        if np.shape(positions)[-2] != self.history:
            raise SctmotError(f"{self.kind} expects T={self.history} history frames, got {np.shape(positions)[-2]}")
        x, m = model_inputs(positions, mask, image_size, self.relative)
        b, n = m.shape
        pad = max(self.min_agents - n, 0)  # the graph's top-k needs neighbours + 1 agents: add masked ones
        feeds = {"positions": _pad_agents(x, pad), "mask": _pad_agents(m, pad)}
        if self.uses_embeddings:
            e = np.zeros((*x.shape[:3], self.embed_dim), np.float32)  # E = 0, as the torch model's None
            e = e if embeddings is None else np.asarray(embeddings, np.float32).reshape(e.shape)
            feeds["embeddings"] = _pad_agents(e, pad)
        return pixel_forecast(self.session.run(None, feeds)[0][:, :n], positions, m, image_size)


def _pad_agents(x: np.ndarray, pad: int) -> np.ndarray:
    """``x`` ``(B, N, ...)`` with ``pad`` zero (masked) agents appended (``x`` itself when ``pad`` is 0)."""
    return x if not pad else np.pad(x, [(0, 0), (0, pad)] + [(0, 0)] * (x.ndim - 2))


class OnnxAppearance:
    """The appearance branch's ONNX export with :meth:`AppearanceBranch.embed`'s interface.

    Args:
        path: the ``.onnx`` file (:func:`~sctmot.export.onnx.export_appearance`).
        threads: onnxruntime intra-op threads.
    """

    def __init__(self, path: str | Path, threads: int = 1) -> None:
        from sctmot.config import from_dict
        from sctmot.models.appearance import AppearanceConfig

        self.session, meta = onnx_session(path, threads)
        if meta.get("kind") != "appearance":
            raise SctmotError(f"{path}: not an appearance branch exported by sctmot")
        self.path, self.config = Path(path), from_dict(AppearanceConfig, meta["config"], str(path))

    def embed(self, image: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Part embeddings ``(N, n, d)`` float32 of ``boxes`` ``(N, 4)`` xyxy in the BGR ``image``."""
        from sctmot.models.appearance import crop_boxes

        c = self.config
        if len(boxes) == 0:
            return np.zeros((0, c.parts, c.dim), np.float32)
        crops = crop_boxes(image, boxes, c).transpose(0, 3, 1, 2).astype(np.float32) / np.float32(255.0)
        return self.session.run(None, {"crops": np.ascontiguousarray(crops)})[0]


def check_backend(backend: str) -> str:
    """``backend`` when it is one of :data:`BACKENDS`, else one error naming the choices."""
    if backend not in BACKENDS:
        raise SctmotError(f"backend {backend!r}: expected {', '.join(BACKENDS[:-1])} or {BACKENDS[-1]}")
    return backend


def resolve_backend(backend: str) -> str:
    """The back-end ``backend`` runs on: ``auto`` is ``onnxruntime`` when onnx, onnxscript and onnxruntime (the
    ``export`` extra) are importable, else ``torch``; the others are themselves.

    onnxruntime is the CPU default because it is faster there for every model of ours and stays fast on a busy
    machine (BENCHMARKS.md, "onnxruntime back-end" and "The detector's thread policy"), with outputs equal to
    PyTorch's to float32 rounding.

    Example:
        >>> resolve_backend("torch")
        'torch'
    """
    if check_backend(backend) != "auto":
        return backend
    from importlib.util import find_spec

    return "onnxruntime" if all(find_spec(m) for m in ("onnx", "onnxscript", "onnxruntime")) else "torch"


def uses_onnx(backend: str) -> bool:
    """Whether ``backend`` (:data:`BACKENDS`) runs our models from their ONNX exports."""
    return resolve_backend(backend) == "onnxruntime"


def fused_module(weights: str | Path, fusion: str | None = None) -> str | None:
    """The fusion module (TG-STFF, IMA) our detector ``weights`` hold or ``fusion`` asks for, else ``None``.
    onnxruntime runs unfused weights only: a fusion's inputs change every frame, and the export of weights that
    hold one is refused even when ``fusion`` is ``none``."""
    from sctmot.io.weights import read_header

    unfused = (None, "none", "identity")
    own = read_header(weights, kinds=("detector",))[2].get("fusion", "identity")
    return own if own not in unfused else fusion if fusion not in unfused else None


def detector_on_onnx(backend: str, weights: str | Path, fusion: str | None = None) -> bool:
    """Whether our detector ``weights`` run from their export on ``backend``: ``onnxruntime`` always (a fused one
    is then refused by :func:`onnx_detector`), ``auto`` when the export extra is installed and the weights are
    unfused (a fused detector stays in PyTorch), ``torch`` never."""
    if not uses_onnx(backend):
        return False
    return backend == "onnxruntime" or fused_module(weights, fusion) is None


def onnx_detector(weights: str | Path, input_size: tuple[int, int] | None = None, fusion: str | None = None) -> Path:
    """The cached export of our detector ``weights`` for :class:`~sctmot.detectors.OnnxDetector`; a fusion module
    other than the identity (the weights' own or ``fusion``) stays in PyTorch: one error asking for the torch
    backend."""
    fused = fused_module(weights, fusion)
    if fused is not None:
        raise SctmotError(
            f"the onnxruntime backend runs unfused detector weights; {weights} with the {fused!r} fusion needs "
            "--backend torch or auto"
        )
    return cached_export(weights, None if input_size is None else (int(input_size[0]), int(input_size[1])))


def onnx_appearance(weights: str | Path | None) -> OnnxAppearance | None:
    """The appearance branch of ``weights`` on onnxruntime (``None``: none, motion only); weights of another kind
    are refused before anything is exported."""
    if weights is None:
        return None
    from sctmot.io.weights import read_header
    from sctmot.models.appearance import KIND

    read_header(weights, kinds=(KIND,))
    return OnnxAppearance(cached_export(weights))


_PREDICTORS: dict[Path, OnnxPredictor] = {}


def onnx_predictor(config: Any) -> OnnxPredictor | None:
    """The export of a :class:`~sctmot.tracking.tracker.TrackerConfig`'s learned predictor (its ``weights`` or
    the bundled file), shared by every tracker of the process as PyTorch predictors are; ``None`` for an
    analytic predictor (the tracker builds it itself)."""
    from sctmot.io.weights import bundled_weights, load_weights, resolve_weights
    from sctmot.motion.learned import is_learned

    if not is_learned(config.predictor):
        return None
    path = resolve_weights(config.weights or bundled_weights(config.predictor))
    kind = load_weights(path).kind
    if kind != config.predictor:
        raise SctmotError(f"{path}: holds {kind!r} weights, the tracker's predictor is {config.predictor!r}")
    if path not in _PREDICTORS:
        _PREDICTORS[path] = OnnxPredictor(cached_export(path))
    return _PREDICTORS[path]
