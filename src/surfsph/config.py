"""Loading, merging and validating the study configuration.

One schema (``workflow/schemas/config.schema.yaml``) serves Snakemake's ``validate()`` and the
CLI.  Config files are deep-merged in the order given, exactly as Snakemake merges
``configfile:`` and ``--configfile`` (later files win key by key).  A case's settings are the
global sections with the case's ``overrides:`` merged over them.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import warnings
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

#: Sections that a case inherits and may override.
CASE_SECTIONS = ("geometry", "waves", "physics", "run", "probes", "averaging")

#: Sections that decide each stage's result (their hash is the stage's rerun trigger).
STAGE_SECTIONS = {
    "bathymetry": ("geometry",),
    "simulate": ("geometry", "waves", "physics", "run", "probes"),
    "extract": ("geometry", "waves", "physics", "run", "probes", "averaging"),
    "average": ("geometry", "waves", "physics", "run", "probes", "averaging"),
}


def schema_path() -> Path:
    """Path of the single config schema (shipped inside the package, linked from workflow/)."""
    return Path(str(resources.files("surfsph") / "data" / "config.schema.yaml"))


def load_schema() -> dict:
    """The schema (a fresh copy; parsed once per process with the C loader when available)."""
    return copy.deepcopy(_parsed_schema(str(schema_path())))


@functools.lru_cache(maxsize=4)
def _parsed_schema(path: str) -> dict:
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    with open(path) as fh:
        return yaml.load(fh, Loader=loader)


def deep_merge(base: dict, override: Mapping) -> dict:
    """Recursively merge ``override`` into a copy of ``base`` (Snakemake's ``update_config``)."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def read_yaml(path: str | Path) -> dict:
    """Read one YAML config file; a missing or malformed file is a one-line ConfigError."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file {p} does not exist")
    try:
        with open(p) as fh:
            data = yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise ConfigError(f"config file {p} is not valid YAML{where}: {problem}") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file {p} must hold a mapping of keys, not a {type(data).__name__}")
    return data


def _format_path(path) -> str:
    parts = [str(p) if not isinstance(p, int) else f"[{p}]" for p in path]
    out = ""
    for part in parts:
        out += part if part.startswith("[") or not out else "." + part
    return out or "<top level>"


def _validator_with_defaults(schema: dict):
    """A Draft 2020-12 validator that fills in ``default:`` values (as Snakemake's validate does)."""
    from jsonschema import Draft202012Validator, validators

    base_properties = Draft202012Validator.VALIDATORS["properties"]

    def set_defaults(validator, properties, instance, schema_):
        if isinstance(instance, dict):
            for prop, subschema in properties.items():
                if "default" in subschema and prop not in instance:
                    instance[prop] = copy.deepcopy(subschema["default"])
        yield from base_properties(validator, properties, instance, schema_)

    cls = validators.extend(Draft202012Validator, {"properties": set_defaults})
    return cls(schema)


def validate_config(config: dict, schema: dict | None = None) -> dict:
    """Validate ``config`` against the schema (filling defaults) plus cross-key rules.

    Returns the completed config; raises :class:`ConfigError` with one line naming the key,
    the offending value and what is allowed.
    """
    from jsonschema.exceptions import best_match

    schema = load_schema() if schema is None else schema
    config = copy.deepcopy(config)
    _check_finite(config, [])
    validator = _validator_with_defaults(schema)
    errors = list(validator.iter_errors(config))
    if errors:
        err = best_match(errors)
        key = _format_path(err.absolute_path)
        raise ConfigError(f"config key {key}: {_short_message(err)}")
    for case_name in config.get("cases", {}):
        resolved = case_config(config, case_name, _validated=True)
        _check_case(case_name, resolved, schema, validator)
    missing = [c for c in config.get("run_cases", []) if c not in config.get("cases", {})]
    if missing:
        raise ConfigError(f"config key run_cases: case {missing[0]!r} is not defined under cases "
                          f"(defined: {', '.join(sorted(config.get('cases', {})))})")
    for message in envelope_warnings(config):
        warnings.warn(message, EnvelopeWarning, stacklevel=2)
    return config


class EnvelopeWarning(UserWarning):
    """A physics setting lies outside the stability envelope measured on this code (README)."""


def envelope_warnings(config: dict) -> list[str]:
    """Warnings (never errors) for physics settings outside the measured safe envelope.

    The envelope is ``surfsph.stability.SAFE_ENVELOPE``: the range of each setting inside which
    every scene of the stability sweep ran without a failure detector tripping (README "Stability
    envelope (measured)").  The global ``physics`` section and every case's merged physics
    (overrides included) are checked; each message names the key, the value and the range.
    """
    try:
        from .stability import SAFE_ENVELOPE
    except Exception:  # the check is advisory: never let it break validation
        return []
    sources = [("physics", config.get("physics"))]
    for name, entry in (config.get("cases") or {}).items():
        over = ((entry or {}).get("overrides") or {}).get("physics") if isinstance(entry, Mapping) else None
        if isinstance(over, Mapping) and over:
            sources.append((f"case {name}: physics", deep_merge(config.get("physics") or {}, over)))
    out = []
    for where, physics in sources:
        if not isinstance(physics, Mapping):
            continue
        for key, allowed in SAFE_ENVELOPE.items():
            if key not in physics:
                continue
            value = physics[key]
            if isinstance(allowed, (set, frozenset)):
                if not isinstance(value, str) or value not in allowed:
                    out.append(f"{where}.{key} = {value!r} is outside the measured stability envelope "
                               f"({', '.join(sorted(allowed))}); see README 'Stability envelope (measured)'")
                continue
            lo, hi = allowed
            try:
                v = float(value)
            except (TypeError, ValueError):
                continue
            if not (lo - 1e-12 <= v <= hi + 1e-12):
                out.append(f"{where}.{key} = {value!r} is outside the measured stability envelope "
                           f"{lo:g} to {hi:g} (runs outside it tripped a failure detector); see README "
                           f"'Stability envelope (measured)'")
    return out


def _check_finite(obj, path: list) -> None:
    """Reject NaN and infinities (YAML .nan/.inf), which JSON-schema range checks let through."""
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ConfigError(f"config key {_format_path(path)}: {obj!r} is not a finite number")
    if isinstance(obj, Mapping):
        for key, value in obj.items():
            _check_finite(value, [*path, key])
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            _check_finite(value, [*path, i])


def _short_message(err) -> str:
    msg = err.message
    if len(msg) > 200:
        msg = msg[:200] + "..."
    sch = err.schema if isinstance(err.schema, dict) else {}
    allowed = []
    if "minimum" in sch or "exclusiveMinimum" in sch or "maximum" in sch or "exclusiveMaximum" in sch:
        lo = sch.get("minimum", sch.get("exclusiveMinimum", "-inf"))
        hi = sch.get("maximum", sch.get("exclusiveMaximum", "inf"))
        allowed.append(f"allowed range {lo} to {hi}")
    if "enum" in sch:
        allowed.append("allowed: " + ", ".join(map(str, sch["enum"])))
    if allowed and "allowed" not in msg:
        msg += " (" + "; ".join(allowed) + ")"
    return msg.replace("\n", " ")


def _check_case(case_name: str, resolved: dict, schema: dict, validator) -> None:
    """Validate a case's merged sections (overrides included) against the section schemas."""
    from jsonschema.exceptions import best_match

    props = schema.get("properties", {})
    for section in CASE_SECTIONS:
        if section not in props:
            continue
        sub = dict(props[section])
        if "$defs" in schema:
            sub["$defs"] = schema["$defs"]
        errors = list(type(validator)(sub).iter_errors(resolved[section]))
        if errors:
            err = best_match(errors)
            key = _format_path([section, *err.absolute_path])
            raise ConfigError(f"case {case_name}: config key {key}: {_short_message(err)}")
    geo = resolved["geometry"]
    if geo["bar_width_m"] >= geo["tank_width_m"]:
        raise ConfigError(f"case {case_name}: geometry.bar_width_m ({geo['bar_width_m']}) must be smaller "
                          f"than geometry.tank_width_m ({geo['tank_width_m']}) to leave a rip channel")
    if resolved["dimensions"] == 2 and resolved.get("line_y_m") is None:
        raise ConfigError(f"case {case_name}: line_y_m is required for a 2D case "
                          f"(the longshore position of the x-z section, 0 to tank_width_m)")
    if resolved.get("line_y_m") is not None and not 0.0 <= resolved["line_y_m"] <= geo["tank_width_m"]:
        raise ConfigError(f"case {case_name}: line_y_m = {resolved['line_y_m']} must lie within "
                          f"0 to tank_width_m = {geo['tank_width_m']}")
    sps = resolved["physics"]["sps"]
    if sps["refresh_interval_steps"] > 1 and not (sps["enabled"] and sps["coupling"] == "lagged"):
        raise ConfigError(f"case {case_name}: physics.sps.refresh_interval_steps = {sps['refresh_interval_steps']} "
                          f"needs physics.sps.enabled: true and physics.sps.coupling: lagged (got coupling "
                          f"{sps['coupling']!r}); 1 works with either")
    if resolved["physics"]["wall_image_slip"] == "no_slip" and resolved["physics"]["wall_images"] != "mirror":
        raise ConfigError(f"case {case_name}: physics.wall_image_slip = no_slip needs physics.wall_images: mirror "
                          f"(got {resolved['physics']['wall_images']!r}); free works with either")
    low, high = resolved["physics"]["gradient_correction"]["support"]
    if not low < high:
        raise ConfigError(f"case {case_name}: physics.gradient_correction.support = [{low}, {high}] must be "
                          f"[low, high] with low < high")
    windows = resolved["averaging"]["windows"]
    names = [w["name"] for w in windows]
    if resolved["averaging"]["primary_window"] not in names:
        raise ConfigError(f"case {case_name}: averaging.primary_window "
                          f"{resolved['averaging']['primary_window']!r} is not one of the windows "
                          f"({', '.join(names)})")
    period = resolved["waves"]["period_s"]
    duration = resolved["run"]["duration_s"]
    spinup = resolved["averaging"]["spinup_periods"] * period
    for w in windows:
        start = w["end_s"] - w["periods"] * period
        if w["end_s"] > duration + 1e-9:
            raise ConfigError(f"case {case_name}: averaging window {w['name']} ends at {w['end_s']} s, after "
                              f"run.duration_s = {duration} s")
        if start < spinup - 1e-9:
            raise ConfigError(f"case {case_name}: averaging window {w['name']} starts at {start:g} s, inside "
                              f"the spin-up ({resolved['averaging']['spinup_periods']} periods = {spinup:g} s)")


def load_config(paths: list[str | Path] | str | Path) -> dict:
    """Read, deep-merge (in order) and validate config files; returns the completed config."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    if not paths:
        raise ConfigError("no config file given (use --config config/config.yaml)")
    merged: dict = {}
    for p in paths:
        merged = deep_merge(merged, read_yaml(p))
    return validate_config(merged)


def case_config(config: dict, case: str, *, _validated: bool = False) -> dict:
    """The settings of one case: its own keys plus every global section, overrides merged in."""
    cases = config.get("cases", {})
    if case not in cases:
        raise ConfigError(f"unknown case {case!r}; defined cases: {', '.join(sorted(cases)) or 'none'}")
    case_entry = cases[case]
    resolved = {k: v for k, v in case_entry.items() if k != "overrides"}
    resolved["name"] = case
    overrides = case_entry.get("overrides", {}) or {}
    for section in CASE_SECTIONS:
        resolved[section] = deep_merge(config.get(section, {}), overrides.get(section, {}))
    return resolved


def particle_spacing(case_cfg: dict, dx: str | float) -> float:
    """Resolve a resolution wildcard (e.g. '0.04') against the case's configured spacings."""
    try:
        value = float(dx)
    except (TypeError, ValueError):
        raise ConfigError(f"particle spacing {dx!r} is not a number") from None
    allowed = case_cfg["particle_spacings_m"]
    for s in allowed:
        if abs(s - value) <= 1e-9 * max(1.0, abs(s)):
            return float(s)
    raise ConfigError(f"particle spacing {dx} m is not configured for case {case_cfg['name']} "
                      f"(allowed: {', '.join(format_dx(s) for s in allowed)})")


def format_dx(dx: float) -> str:
    """The resolution wildcard for a particle spacing: 0.04 -> '0.04'."""
    return f"{dx:g}"


# Keys added after results and checkpoints existed, with the value that reproduces the behaviour
# from before they existed.  At that value they are left out of every hash, so that a new option at
# its neutral default neither reruns a finished study stage nor refuses a checkpoint of a long run.
HASH_NEUTRAL_DEFAULTS = {("physics", "sps", "refresh_interval_steps"): 1,
                         ("physics", "wall_image_slip"): "free",
                         ("physics", "gradient_correction", "wall_clearance_ratio"): 0.0,
                         ("physics", "shifting"): {"mode": "none", "coefficient": 2.0,
                                                   "free_surface_divergence_2d": 1.5,
                                                   "free_surface_divergence_3d": 2.75, "max_shift_ratio": 0.05}}


def _without_neutral_defaults(obj: Any) -> Any:
    if not isinstance(obj, Mapping) or not any(path[0] in obj for path in HASH_NEUTRAL_DEFAULTS):
        return obj
    out = copy.deepcopy(dict(obj))
    for path, neutral in HASH_NEUTRAL_DEFAULTS.items():
        node = out
        for key in path[:-1]:
            node = node.get(key) if isinstance(node, Mapping) else None
        if isinstance(node, dict) and path[-1] in node and node[path[-1]] == neutral:
            del node[path[-1]]
    return out


def config_hash(obj: Any) -> str:
    """A short stable hash of a JSON-serialisable config fragment (keys of
    :data:`HASH_NEUTRAL_DEFAULTS` at their neutral value left out)."""
    blob = json.dumps(_without_neutral_defaults(obj), sort_keys=True, separators=(",", ":"), default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def stage_hash(case_cfg: dict, stage: str, dx: float | None = None) -> str:
    """Hash of what decides a stage's result for a case (and resolution)."""
    keys = {k: case_cfg[k] for k in ("crest_depth_m", "dimensions", "line_y_m") if k in case_cfg}
    frag = {"case": keys, "dx": dx, **{s: case_cfg[s] for s in STAGE_SECTIONS[stage]}}
    return config_hash(frag)
