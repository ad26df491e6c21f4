"""Registries build by name and reject typos; every recipe and preset is written once, as YAML."""

from __future__ import annotations

import pytest

from sctmot.config import CONFIG_DIR, load_config, load_yaml, parse_overrides, to_dict, with_overrides
from sctmot.errors import SctmotError
from sctmot.registry import Registry


def test_build_rejects_an_unknown_keyword_naming_it():
    from sctmot.motion import build_predictor

    with pytest.raises(SctmotError, match=r"motion predictor 'kalman': unknown argument\(s\) \['horizn'\]"):
        build_predictor("kalman", horizn=3)
    with pytest.raises(SctmotError, match=r"unknown argument\(s\) \['horizn'\]"):
        build_predictor("smtp", horizn=3)
    assert build_predictor("kalman", horizon=3).horizon == 3


def test_fusion_factory_rejects_unknown_keywords():
    from sctmot.models.fusion import build_fusion

    with pytest.raises(SctmotError, match=r"fusion 'identity': unknown argument\(s\) \['gain'\]"):
        build_fusion("identity", (8, 16, 32), gain=2.0)


def test_plugins_fill_a_registry_on_first_lookup():
    reg: Registry = Registry("thing", plugins=("sctmot.motion.cv",))
    assert reg.names() == []  # sctmot.motion.cv registers into PREDICTORS, not here: loading ran, found nothing
    from sctmot.motion import PREDICTORS

    assert {"cv", "cv-last", "kalman", "smtp", "eqmotion"} <= set(PREDICTORS.names())


def test_learned_models_are_predictor_registry_entries():
    from sctmot.motion import PREDICTORS
    from sctmot.motion.learned import LearnedModel, is_learned

    assert isinstance(PREDICTORS.get("smtp"), LearnedModel) and is_learned("eqmotion") and not is_learned("cv")


def test_every_tracker_is_built_by_name_with_its_grid():
    from sctmot.tracking import TRACKERS, SCTTracker

    assert "sctmot" in TRACKERS and TRACKERS.get("sctmot") is SCTTracker
    for name in ("bytetrack", "ocsort", "hybridsort", "botsort", "deepocsort", "rf-sort", "rf-bytetrack", "rf-ocsort"):
        cls = TRACKERS.get(name)
        assert cls.search_space and not cls.motion_swappable
    trk = SCTTracker.from_params((320, 240), {"predictor": "cv", "spatial.sigma": 0.8})
    assert trk.config.spatial.sigma == 0.8 and trk.image_size == (320, 240)


@pytest.mark.parametrize(
    "overrides, field",
    [({"spatial.sigmaa": 1.0}, "sigmaa"), ({"windw": 3}, "windw")],
)
def test_a_typo_in_an_override_is_an_error_naming_the_field(overrides, field):
    from sctmot.tracking import TrackerConfig

    with pytest.raises(SctmotError, match=field):
        with_overrides(TrackerConfig(), overrides, "--set")


def test_a_typo_in_a_yaml_is_an_error_naming_the_file_and_field(tmp_path):
    from sctmot.tracking import TrackerConfig

    bad = tmp_path / "t.yaml"
    bad.write_text("high_tresh: 0.4\n")
    with pytest.raises(SctmotError, match=r"t\.yaml: unknown field\(s\) \['high_tresh'\]"):
        load_config(TrackerConfig, bad)


def test_a_typo_in_a_model_override_is_an_error():
    from sctmot.train.motion import recipe_config

    with pytest.raises(SctmotError, match="model: unknown field.*'ancor'"):  # with the recipe, before any data
        recipe_config(None, {"epochs": 1}, ["ancor=kalman"])


def test_a_value_unlike_the_field_is_an_error_naming_it():
    from sctmot.config import from_dict
    from sctmot.models.smtp import SMTPConfig

    with pytest.raises(SctmotError, match="model: embed_residual: expected a value like False, got 'maybe'"):
        from_dict(SMTPConfig, {"embed_residual": "maybe"}, "model")
    with pytest.raises(SctmotError, match="model: f: expected"):
        from_dict(SMTPConfig, {"f": 1.5}, "model")
    assert from_dict(SMTPConfig, {"radius": 1}, "model").radius == 1.0  # ints promote to floats


# --- every preset written once ------------------------------------------------------------------------------


def _defaults_written_out():
    from sctmot.detections import PerturbConfig
    from sctmot.models.appearance import AppearanceConfig
    from sctmot.models.detector import DetectorConfig
    from sctmot.pipeline import PipelineConfig
    from sctmot.tracking import TrackerConfig
    from sctmot.train.appearance import TrainAppearanceConfig
    from sctmot.train.assoc import TrainAssocConfig

    return [
        ("train-assoc", TrainAssocConfig, None),
        ("tracker", TrackerConfig, None),
        ("pipeline", PipelineConfig, None),
        ("appearance", AppearanceConfig, None),
        ("train-appearance", TrainAppearanceConfig, None),
        ("perturb-medium", PerturbConfig, None),
        ("detector-tiny", DetectorConfig, "model"),
    ]


@pytest.mark.parametrize("name, cls, section", _defaults_written_out(), ids=lambda x: getattr(x, "__name__", x))
def test_a_yaml_that_writes_out_the_defaults_equals_them(name, cls, section):
    from sctmot.config import from_dict

    data = load_yaml(CONFIG_DIR / f"{name}.yaml")
    assert from_dict(cls, data[section] if section else data, name) == cls()


def test_perturb_presets_are_the_yaml_files():
    from sctmot.detections import PERTURB_PRESETS, PerturbConfig

    assert PERTURB_PRESETS["medium"] == PerturbConfig()
    assert PERTURB_PRESETS["hard"].miss_rate == load_yaml(CONFIG_DIR / "perturb-hard.yaml")["miss_rate"]


def test_detector_presets_are_read_from_their_yaml():
    from sctmot.models.detector import DetectorConfig

    for name in ("nano", "tiny", "s"):
        model = load_yaml(CONFIG_DIR / f"detector-{name}.yaml")["model"]
        cfg = DetectorConfig.preset(name)
        assert (cfg.depth, cfg.width, cfg.depthwise) == (model["depth"], model["width"], model["depthwise"])
    with pytest.raises(SctmotError, match="unknown detector preset 'huge'"):
        DetectorConfig.preset("huge")


@pytest.mark.parametrize("kind", ["smtp", "eqmotion"])
def test_the_shipped_weights_were_trained_with_their_recipe_file(kind):
    """The recipe YAML is the one copy of the training settings: it must equal what the weights record."""
    from sctmot.io.weights import load_weights
    from sctmot.train.motion import TrainMotionConfig

    stored = load_weights(kind).info
    recipe = to_dict(load_config(TrainMotionConfig, f"train-motion-{kind}"))
    assert stored["recipe"] == f"train-motion-{kind}"
    assert recipe == {**to_dict(TrainMotionConfig()), **stored["train_config"]}  # fields added since: defaults


def test_the_shipped_appearance_weights_were_trained_with_their_recipe_file():
    from sctmot.io.weights import load_weights
    from sctmot.train.appearance import TrainAppearanceConfig

    stored = load_weights("appearance-synthswarm").info
    recipe = to_dict(load_config(TrainAppearanceConfig, "train-appearance"))
    assert stored["recipe"] == "train-appearance"
    trained = {**to_dict(TrainAppearanceConfig()), **stored["train_config"]}
    assert {**recipe, "threads": None} == {**trained, "threads": None}  # --threads is the machine's, not the recipe's


def test_a_nested_override_sets_the_given_fields_and_keeps_the_others():
    from sctmot.config import with_overrides
    from sctmot.pipeline import PipelineConfig
    from sctmot.tracking import TrackerConfig

    cfg = PipelineConfig(tracker=TrackerConfig(window=20))
    out = with_overrides(cfg, {"tracker": {}, "cmc": {"method": "none"}})
    assert out.tracker == cfg.tracker and out.cmc.method == "none" and out.cmc.downscale == cfg.cmc.downscale


def test_tuples_are_checked_value_by_value_and_by_length_unless_variable():
    from sctmot.config import from_dict
    from sctmot.detections.perturb import PerturbConfig
    from sctmot.sim.camera import CameraConfig

    with pytest.raises(SctmotError, match=r"burst_len\[0\]: expected a value like 3, got 3.5"):
        from_dict(PerturbConfig, {"burst_len": [3.5, 10]})
    with pytest.raises(SctmotError, match="burst_len: expected 2 values"):
        from_dict(PerturbConfig, {"burst_len": [3]})
    assert from_dict(CameraConfig, {"modes": ["pan"]}).modes == ("pan",)  # tuple[str, ...]: any length


def test_nested_overrides_merge_at_every_depth_and_null_is_one_error():
    from sctmot.config import with_overrides
    from sctmot.pipeline import PipelineConfig
    from sctmot.tracking import TrackerConfig
    from sctmot.tracking.similarity import SpatialParams

    cfg = PipelineConfig(tracker=TrackerConfig(spatial=SpatialParams(sigma=0.45)))
    out = with_overrides(cfg, {"tracker": {"spatial": {"gate": 2.0}}})
    assert out.tracker.spatial.sigma == 0.45 and out.tracker.spatial.gate == 2.0
    with pytest.raises(SctmotError, match="cmc"):
        with_overrides(cfg, {"cmc": None})


def test_yaml_merge_keys_are_read_and_exponents_with_a_fraction_are_numbers(tmp_path):
    from sctmot.config import load_config
    from sctmot.tracking import TrackerConfig

    (tmp_path / "t.yaml").write_text("spatial:\n  <<: {sigma: 0.5}\n  recency: 0.25\nsmoothing: 1.5e-1\n")
    cfg = load_config(TrackerConfig, tmp_path / "t.yaml")
    assert cfg.spatial.sigma == 0.5 and cfg.spatial.recency == 0.25 and cfg.smoothing == 0.15


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("010", 10),  # YAML 1.1: octal 8
        ("0x10", 16),
        ("0o17", 15),
        ("1e-3", 0.001),  # YAML 1.1: text
        ("-.5", -0.5),
        (".inf", float("inf")),
        ("1:30", "1:30"),  # YAML 1.1: 90 (base 60)
        ("1_000", "1_000"),  # YAML 1.1: 1000
        ("0b11", "0b11"),  # YAML 1.1: 3
    ],
)
def test_numbers_in_configs_and_overrides_are_read_as_yaml_1_2_reads_them(text, value, tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(f"x: {text}\n")
    assert load_yaml(path)["x"] == value and type(load_yaml(path)["x"]) is type(value)
    assert parse_overrides([f"x={text}"], "--set")["x"] == value


def test_a_window_in_base_60_is_refused_not_read_as_ninety():
    from sctmot.tracking import TrackerConfig

    with pytest.raises(SctmotError, match="window: expected a value like 16, got '1:30'"):
        with_overrides(TrackerConfig(), parse_overrides(["window=1:30"], "--set"))
