"""The import-layer contract: every module imports only from its own layer or the layers below it.

Layers, bottom to top (a module belongs to the layer of its longest matching prefix)::

    errors, registry, config, boxes      shared vocabulary
    io                                   files, sequences, frames, weights, reports
    sim, detections, motion core         simulator; public detections; predictor interface and analytic models
    models                               nn.Modules only
    motion.learned/specs, eval,          learned-model adapters; every score; the detectors the
      detectors                            pipeline can run
    tracking, integrations               the trackers; supervision Detections in and out
    train, viz, pipeline, parallel,      training, figures, the image pipeline and its workers,
      export                               deployment
    bench, demo                          every comparison and speed figure; the demo
    cli                                  thin command-line wrappers

Imports inside functions count too: a lazy import is still a dependency.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "sctmot"

LAYERS: list[tuple[str, ...]] = [
    ("sctmot.errors", "sctmot.registry", "sctmot.config", "sctmot.boxes", "sctmot.textfile", "sctmot.threads"),
    ("sctmot.io",),
    ("sctmot.sim", "sctmot.detections", "sctmot.motion"),
    ("sctmot.models",),
    ("sctmot.motion.learned", "sctmot.motion.specs", "sctmot.eval", "sctmot.detectors"),
    ("sctmot.tracking", "sctmot.integrations"),
    ("sctmot.train", "sctmot.viz", "sctmot.pipeline", "sctmot.parallel", "sctmot.export"),
    ("sctmot.bench", "sctmot.demo"),
    ("sctmot.cli", "sctmot.__main__"),
]


def layer_of(module: str) -> int | None:
    """The layer index of ``module`` (longest matching prefix), ``None`` for the root package ``sctmot``."""
    best, best_len = None, -1
    for i, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best_len:
                best, best_len = i, len(p)
    return best


def module_name(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> list[tuple[int, str]]:
    """``(line, module)`` of every ``sctmot`` import in the file, at any depth."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("sctmot")]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("sctmot"):
            out.append((node.lineno, node.module))
    return out


FILES = sorted(SRC.rglob("*.py"))


def test_every_module_has_a_layer():
    assert FILES, f"no source found under {SRC}"
    missing = [module_name(f) for f in FILES if module_name(f) != "sctmot" and layer_of(module_name(f)) is None]
    assert not missing


@pytest.mark.parametrize("path", FILES, ids=lambda p: module_name(p))
def test_imports_only_from_the_same_or_lower_layers(path: Path):
    me = module_name(path)
    mine = layer_of(me)
    if mine is None:  # the root package re-exports the public API
        return
    bad = [
        f"{path.relative_to(SRC.parent)}:{line}: {me} (layer {mine}) imports {mod} (layer {layer_of(mod)})"
        for line, mod in imports_of(path)
        if (layer_of(mod) or 0) > mine
    ]
    assert not bad, "\n".join(bad)


def test_the_contract_catches_an_upward_import():
    assert layer_of("sctmot.io.mot") < layer_of("sctmot.cli.track_cmd")
    assert layer_of("sctmot.motion.learned") > layer_of("sctmot.models.smtp") > layer_of("sctmot.motion.geometry")
