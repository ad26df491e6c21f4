from __future__ import annotations

import numpy as np

from sctmot.boxes import iou_matrix


def test_iou_matrix_values():
    a = np.array([[0.0, 0, 10, 10]])
    b = np.array([[0.0, 0, 10, 10], [5.0, 0, 15, 10], [20.0, 20, 30, 30]])
    np.testing.assert_allclose(iou_matrix(a, b), [[1.0, 1 / 3, 0.0]])


def test_iou_matrix_empty_and_degenerate():
    assert iou_matrix(np.zeros((0, 4)), np.zeros((3, 4))).shape == (0, 3)
    assert iou_matrix(np.zeros((2, 4)), np.zeros((0, 4))).shape == (2, 0)
    point = np.array([[5.0, 5, 5, 5]])  # zero area: IoU 0, not NaN
    assert iou_matrix(point, point).tolist() == [[0.0]]
