"""Feature heatmaps of the fusion hook's output (:mod:`sctmot.viz.heatmaps`, the paper's Fig. 7)."""

from __future__ import annotations

import numpy as np
import torch

from sctmot.models.detector import Detector, DetectorConfig, Letterbox
from sctmot.viz.heatmaps import FusedFeatures, box_contrast, energy_map, write_heatmap_sheet


def test_energy_map_puts_a_hot_cell_where_it_is_on_the_original_frame():
    # a 200x100 frame letterboxed into 128x128: scale 0.64, 32 rows of padding above (stride 8: 16x16 cells)
    lb = Letterbox.fit((200, 100), (128, 128))
    assert lb.pad == (0, 32)
    feat = torch.zeros(4, 16, 16)
    feat[:, 8, 4] = 1.0  # cell centre (36, 68) on the canvas -> (56.25, 56.25) on the frame
    e = energy_map(feat, lb, (200, 100))
    assert e.shape == (100, 200)
    y, x = np.unravel_index(np.argmax(e), e.shape)
    assert abs(x - 56) <= 7 and abs(y - 56) <= 7


def test_box_contrast():
    e = np.ones((10, 10))
    e[2:4, 2:4] = 5.0
    assert box_contrast(e, np.array([[2, 2, 4, 4]])) == 5.0
    assert np.isnan(box_contrast(e, np.zeros((0, 4))))


def test_fused_features_record_what_the_head_reads_and_the_sheet_is_written(tmp_path):
    model = Detector(DetectorConfig(input_size=(128, 64))).eval()
    with FusedFeatures(model) as rec, torch.no_grad():
        model(torch.rand(1, 3, 64, 128) * 255)
        ref = model.features(torch.rand(1, 3, 64, 128) * 255)[0]
    assert rec.last is not None and rec.last.shape == ref.shape and rec.stride == 8
    assert not model.fusion._forward_hooks  # closed: the hook is gone
    frames = [np.zeros((64, 128, 3), np.uint8)] * 2
    lb = Letterbox.fit((128, 64), (128, 64))
    e = energy_map(rec.last[0], lb, (128, 64))
    maps = {"none": [e, e], "fused": [2 * e, 2 * e]}
    out = write_heatmap_sheet(frames, maps, tmp_path / "fig.png", [np.array([[10, 10, 20, 20]])] * 2, reference="none")
    assert out.stat().st_size > 1000
