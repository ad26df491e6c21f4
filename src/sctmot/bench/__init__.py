"""Every comparison and speed figure: back-end trackers (:mod:`sctmot.bench.backend`), the detector
(:mod:`sctmot.bench.detector`) and the simulator (:mod:`sctmot.bench.simulator`), timed by :mod:`sctmot.bench.timer`.

Importing this package is light (the CLI reads the defaults below for ``--help``); the modules load their
dependencies when imported.
"""

#: The rows of ``sctmot bench backend`` unless ``--trackers`` says otherwise.
DEFAULT_TRACKERS = "sctmot,sctmot+kalman,sctmot+cv,sctmot+eqmotion,bytetrack,ocsort,hybridsort,botsort,deepocsort"
