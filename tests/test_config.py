"""Config schema and loader: the shipped configs validate, defaults fill in, bad input is one ConfigError."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from surfsph.config import (case_config, deep_merge, load_config, load_schema, particle_spacing,
                            read_yaml, validate_config)
from surfsph.errors import ConfigError

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "config.yaml"
CI = REPO / "config" / "ci.yaml"
QUICK = REPO / "config" / "quick.yaml"
OPTIONS_2D = REPO / "config" / "options_bar2d.yaml"
OPTIONS_3D = REPO / "config" / "options_3d.yaml"


def write(tmp_path: Path, data, name="c.yaml") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


@pytest.fixture(scope="module")
def raw() -> dict:
    return read_yaml(CONFIG)


@pytest.mark.parametrize("files", [[CONFIG], [CONFIG, CI], [CONFIG, QUICK], [CONFIG, OPTIONS_2D],
                                   [CONFIG, OPTIONS_3D]],
                         ids=["full", "ci", "quick", "options_bar2d", "options_3d"])
def test_shipped_configs_validate(files):
    cfg = load_config(files)
    for case in cfg["run_cases"]:
        resolved = case_config(cfg, case)
        for dx in resolved["particle_spacings_m"]:
            assert particle_spacing(resolved, f"{dx:g}") == dx


def test_ci_overlay_settings():
    cfg = load_config([CONFIG, CI])
    assert cfg["run_cases"] == ["ci", "ci_fast", "ci_full_lists"]
    ci = case_config(cfg, "ci")
    # ci_fast: the same scene and sampling with the speed options, measured against ci
    fast = case_config(cfg, "ci_fast")
    assert fast["variant_of"] == "ci" and fast["variant"] == "fast"
    assert (fast["physics"]["boundary_model"], fast["physics"]["sps"]["coupling"],
            fast["physics"]["integrator"]) == ("analytic", "lagged", "verlet")
    assert ci["physics"]["boundary_model"] == "particles" and ci["physics"]["integrator"] == "predictor_corrector"
    # ci_full_lists: the same with pair symmetry off (the reference of the default)
    full = case_config(cfg, "ci_full_lists")
    assert full["variant_of"] == "ci" and full["variant"] == "full_lists"
    assert ci["physics"]["pair_symmetry"] is True and full["physics"]["pair_symmetry"] is False
    assert {k: v for k, v in full["physics"].items() if k != "pair_symmetry"} == \
        {k: v for k, v in ci["physics"].items() if k != "pair_symmetry"}
    for section in ("run", "averaging", "probes", "geometry", "waves"):
        assert fast[section] == ci[section], section
        assert full[section] == ci[section], section
    assert ci["particle_spacings_m"] == [0.1] and ci["dimensions"] == 3
    assert ci["run"]["duration_s"] == pytest.approx(2 * ci["waves"]["period_s"])
    assert ci["averaging"]["primary_window"] == "last1"
    assert ci["probes"]["grid"]["spacing_x_m"] == 0.5
    # overrides merge key by key: untouched keys keep the global value
    assert ci["probes"]["grid"]["x_min_m"] == cfg["probes"]["grid"]["x_min_m"]
    assert ci["run"]["probe_samples_per_period"] == cfg["run"]["probe_samples_per_period"]
    # the overlay adds a case; the study's cases are still defined
    assert "test1a" in cfg["cases"]


def test_options_3d_overlay_is_test3_mirror_with_sps_refresh():
    """The 3D overlay's case is test3_mirror with one key changed: the SPS refresh interval."""
    cfg = load_config([CONFIG, OPTIONS_3D])
    mirror = case_config(cfg, "test3_mirror")
    sps5 = case_config(cfg, "test3_mirror_sps5")
    assert sps5["variant_of"] == "test3_mirror"
    assert mirror["physics"]["sps"]["refresh_interval_steps"] == 1
    assert sps5["physics"]["sps"]["refresh_interval_steps"] == 5
    sps5["physics"]["sps"]["refresh_interval_steps"] = 1
    assert sps5["physics"] == mirror["physics"]
    for section in ("run", "averaging", "probes", "geometry", "waves", "particle_spacings_m",
                    "dimensions", "crest_depth_m"):
        assert sps5[section] == mirror[section], section


def test_quick_overlay_is_2d_bar_line():
    q = case_config(load_config([CONFIG, QUICK]), "quick")
    assert q["dimensions"] == 2 and q["line_y_m"] == 1.5 and q["crest_depth_m"] == 0.10


def test_defaults_fill_in_and_match_config_yaml(raw):
    """A config with only cases and run_cases gets every section from the schema's defaults,
    and those defaults are the values config/config.yaml states (methods.md / seed)."""
    minimal = {"run_cases": ["a"], "cases": {"a": {"crest_depth_m": 0.15, "particle_spacings_m": [0.02]}}}
    cfg = validate_config(minimal)
    assert cfg["cases"]["a"]["dimensions"] == 3
    for section in ("geometry", "waves", "physics", "run", "probes", "averaging"):
        assert cfg[section] == raw[section], section
    # spot checks against methods.md / the seed
    assert cfg["physics"]["smoothing_length_ratio"] == 1.3
    assert cfg["physics"]["tait_exponent"] == 7.0
    assert cfg["physics"]["cfl_factor"] == 0.3
    assert cfg["physics"]["shepard_interval_steps"] == 20
    assert cfg["waves"]["height_m"] == 0.19 and cfg["waves"]["period_s"] == 1.5
    assert cfg["geometry"]["base_slope"] == pytest.approx(1 / 27)
    assert cfg["geometry"]["beach_slope"] == pytest.approx(1 / 17)


def test_partial_section_gets_remaining_defaults():
    cfg = validate_config({"run_cases": ["a"], "cases": {"a": {"crest_depth_m": 0.1, "particle_spacings_m": [0.04]}},
                           "physics": {"cfl_factor": 0.2, "sps": {"enabled": False}}})
    assert cfg["physics"]["cfl_factor"] == 0.2
    assert cfg["physics"]["tait_exponent"] == 7.0
    assert cfg["physics"]["sps"] == {"enabled": False, "smagorinsky_constant": 0.12, "isotropic_constant": 0.0066,
                                     "coupling": "prepass", "refresh_interval_steps": 1}


def test_every_schema_leaf_has_description_type_default():
    schema = load_schema()

    def walk(node, path, in_case=False):
        assert "description" in node, path
        if node.get("type") == "object" and "properties" in node:
            assert node.get("additionalProperties") is False, path
            for k, sub in node["properties"].items():
                walk(sub, f"{path}.{k}", in_case)
        elif path.split(".")[1] not in ("cases", "run_cases") and "items" not in node:
            assert "default" in node, path
            assert "type" in node or "enum" in node, path
            if node.get("type") in ("number", "integer"):
                assert ("minimum" in node or "exclusiveMinimum" in node) and "maximum" in node, path

    for key, sub in schema["properties"].items():
        walk(sub, f".{key}")


def mutate(raw, path, value):
    cfg = copy.deepcopy(raw)
    node = cfg
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return cfg


@pytest.mark.parametrize("path,value,names", [
    (("geometry", "bar_widht_m"), 3.0, ["bar_widht_m"]),
    (("physics", "sps", "smagorinksy"), 0.1, ["physics.sps", "smagorinksy"]),
    (("cases", "test1a", "crest_dept_m"), 0.1, ["cases.test1a", "crest_dept_m"]),
    (("physics", "cfl_factor"), 5.0, ["physics.cfl_factor", "5.0"]),
    (("geometry", "bar_height_m"), -0.1, ["geometry.bar_height_m"]),
    (("cases", "test3", "particle_spacings_m"), [0.001], ["cases.test3.particle_spacings_m"]),
    (("waves", "period_s"), "long", ["waves.period_s", "long"]),
    (("physics", "shepard_interval_steps"), 2.5, ["physics.shepard_interval_steps"]),
    (("physics", "integrator"), "euler", ["physics.integrator", "predictor_corrector"]),
    (("waves", "second_order"), "yes", ["waves.second_order"]),
    (("cases", "test1a", "dimensions"), 1, ["cases.test1a.dimensions"]),
    (("run", "duration_s"), float("nan"), ["run.duration_s"]),
    (("run_cases",), ["test1a", "nosuch"], ["run_cases", "nosuch"]),
    (("averaging", "primary_window"), "last99", ["primary_window", "last99"]),
    (("physics", "sps", "refresh_interval_steps"), 0, ["physics.sps.refresh_interval_steps", "1 to 100"]),
    # N > 1 holds the lagged stress: refused with the default coupling (prepass), naming both keys
    (("physics", "sps", "refresh_interval_steps"), 5, ["refresh_interval_steps", "coupling", "prepass"]),
])
def test_bad_values_name_the_key(raw, path, value, names):
    with pytest.raises(ConfigError) as info:
        validate_config(mutate(raw, path, value))
    msg = str(info.value)
    assert "\n" not in msg
    for name in names:
        assert name in msg, (name, msg)


def test_bad_case_override_names_case_and_key(raw):
    cfg = mutate(raw, ("cases", "test1a", "overrides"), {"geometry": {"bar_hieght_m": 0.2}})
    with pytest.raises(ConfigError, match=r"test1a.*bar_hieght_m"):
        validate_config(cfg)
    cfg = mutate(raw, ("cases", "test1a", "overrides"), {"physics": {"cfl_factor": 9.0}})
    with pytest.raises(ConfigError, match=r"test1a.*physics\.cfl_factor"):
        validate_config(cfg)
    cfg = mutate(raw, ("cases", "test1a", "overrides"), {"wave": {}})
    with pytest.raises(ConfigError, match="wave"):
        validate_config(cfg)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml"):
        load_config([CONFIG, tmp_path / "nope.yaml"])


def test_bad_yaml(tmp_path):
    p = write(tmp_path, "run_cases: [a\ncases: {\n")
    with pytest.raises(ConfigError, match=r"c\.yaml.*YAML"):
        load_config([p])


def test_non_mapping_yaml(tmp_path):
    with pytest.raises(ConfigError, match="mapping"):
        load_config([write(tmp_path, "- 1\n- 2\n")])


def test_overlays_merge_in_order(tmp_path):
    a = write(tmp_path, {"waves": {"height_m": 0.1}}, "a.yaml")
    b = write(tmp_path, {"waves": {"height_m": 0.2}}, "b.yaml")
    assert load_config([CONFIG, a, b])["waves"]["height_m"] == 0.2
    assert load_config([CONFIG, b, a])["waves"]["height_m"] == 0.1
    assert load_config([CONFIG, a])["waves"]["period_s"] == 1.5  # merged key by key


# --- fuzz: random leaves replaced by random values give ConfigError or success, nothing else ------

def _leaf_paths(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaf_paths(v, (*path, k))
    elif isinstance(obj, list):
        yield path
        for i, v in enumerate(obj):
            yield from _leaf_paths(v, (*path, i))
    else:
        yield path


_RAW = read_yaml(CONFIG)
_RAW = deep_merge(_RAW, read_yaml(CI))
_PATHS = [p for p in _leaf_paths(_RAW) if p] + [("cases",), ("geometry",), ("probes", "grid")]

_scalar = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
_value = st.recursive(_scalar, lambda kids: st.one_of(st.lists(kids, max_size=3),
                                                      st.dictionaries(st.text(max_size=6), kids, max_size=3)),
                      max_leaves=6)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(_PATHS), _value), min_size=1, max_size=3))
def test_fuzz_only_config_errors(mutations):
    cfg = copy.deepcopy(_RAW)
    for path, value in mutations:
        node = cfg
        try:
            for k in path[:-1]:
                node = node[k]
            node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed the parent
    try:
        out = validate_config(cfg)
    except ConfigError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert isinstance(out, dict)
    for case in out["run_cases"]:
        resolved = case_config(out, case)
        assert all(math.isfinite(v) for v in resolved["geometry"].values() if isinstance(v, float))


def test_config_readme_table_is_generated_from_the_schema():
    """config/README.md's key table is `python -m surfsph.config_doc config/README.md` output, so
    every schema key is documented with its current default and range."""
    from surfsph.config_doc import rewrite

    readme = Path(__file__).resolve().parents[1] / "config" / "README.md"
    assert rewrite(readme) == readme.read_text(), "run: python -m surfsph.config_doc config/README.md"


def test_a_new_option_at_its_neutral_default_keeps_every_hash():
    """sps.refresh_interval_steps = 1 (the behaviour from before the key existed) is left out of the
    stage and checkpoint hashes, so that adding the key reruns nothing and refuses no checkpoint;
    any other value changes them."""
    from surfsph.config import stage_hash
    from surfsph.simulation_run import checkpoint_hash

    case = case_config(load_config([CONFIG]), "test3_mirror")
    assert case["physics"]["sps"]["refresh_interval_steps"] == 1
    before = copy.deepcopy(case)
    del before["physics"]["sps"]["refresh_interval_steps"]  # a config from before the key
    assert stage_hash(case, "simulate", 0.04) == stage_hash(before, "simulate", 0.04)
    assert checkpoint_hash(case, 0.04) == checkpoint_hash(before, 0.04)
    changed = copy.deepcopy(case)
    changed["physics"]["sps"]["refresh_interval_steps"] = 5
    assert stage_hash(changed, "simulate", 0.04) != stage_hash(case, "simulate", 0.04)
    assert checkpoint_hash(changed, 0.04) != checkpoint_hash(case, 0.04)
    assert case["physics"]["sps"]["refresh_interval_steps"] == 1  # the hash did not edit its input
