"""Model export for deployment: the detector to ONNX (:mod:`sctmot.export.onnx`), run with onnxruntime by
:class:`sctmot.detectors.OnnxDetector`. Needs the ``export`` extra (``pip install 'sctmot[export]'``)."""
