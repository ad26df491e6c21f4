"""The detector's NMS (OpenCV) keeps exactly the boxes torchvision's ``ops.nms`` keeps, in the same order."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torchvision

from sctmot.models.detector.postprocess import nms


@pytest.mark.parametrize("iou", [0.1, 0.3, 0.45, 0.7])
@pytest.mark.parametrize("seed", range(5))
def test_nms_keeps_what_torchvision_keeps(iou: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 400
    centre = rng.uniform(0, 300, (n, 2)) if seed % 2 else rng.normal(150, 15, (n, 2))  # spread out or one cluster
    size = rng.uniform(4, 30, (n, 2))
    boxes = np.concatenate([centre - size / 2, centre + size / 2], 1).astype(np.float32)
    scores = rng.uniform(0.01, 1.0, n).astype(np.float32)
    ref = torchvision.ops.nms(torch.from_numpy(boxes), torch.from_numpy(scores), iou).numpy()
    np.testing.assert_array_equal(nms(boxes, scores, iou), ref)


def test_nms_of_nothing_is_empty() -> None:
    assert nms(np.zeros((0, 4)), np.zeros(0), 0.1).shape == (0,)
