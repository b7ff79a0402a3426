"""Regenerate the key table of config/README.md from the schema (the one source of key docs).

    python -m surfsph.config_doc config/README.md      # rewrite the "## Sections" table in place

tests/test_config.py checks that the committed table is what this produces.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from .config import CASE_SECTIONS, load_schema

_UNITS = [("_m2_s", "m²/s"), ("_kg_m3", "kg/m³"), ("_m_s2", "m/s²"), ("_m_s", "m/s"), ("_s", "s"), ("_m", "m")]


def _units(key: str, spec: dict) -> str:
    if spec.get("type") in ("string", "boolean") or "enum" in spec:
        return "—"
    for suffix, unit in _UNITS:
        if key.endswith(suffix):
            return unit
    return "1"


def _range(spec: dict) -> str:
    if "enum" in spec:
        return " / ".join(str(v) for v in spec["enum"])
    lo = spec.get("minimum", spec.get("exclusiveMinimum"))
    hi = spec.get("maximum", spec.get("exclusiveMaximum"))
    if lo is None and hi is None:
        return spec.get("type", "")
    return f"{lo if lo is not None else '−∞'} … {hi if hi is not None else '∞'}"


def _tags(text: str) -> str:
    tags = [t for t in ("seed", "methods", "assumed") if f"[{t}]" in text]
    return ", ".join(tags) if tags else "—"


def _default(spec: dict) -> str:
    if "default" not in spec:
        return "none"
    d = spec["default"]
    return f"`{str(d).lower() if isinstance(d, bool) else d}`"


def rows(schema: dict | None = None) -> list[str]:
    """One Markdown row per leaf key of the global sections."""
    schema = load_schema() if schema is None else schema
    out = []

    def walk(prefix: str, spec: dict) -> None:
        if spec.get("type") == "object" and "properties" in spec:
            for k, sub in spec["properties"].items():
                walk(f"{prefix}.{k}", sub)
            return
        key = prefix.rsplit(".", 1)[-1]
        desc = " ".join(str(spec.get("description", "")).split()).replace("|", "\\|")
        out.append(f"| `{prefix}` | {_units(key, spec)} | {_default(spec)} | {_range(spec)} | {desc} | {_tags(desc)} |")

    for section in CASE_SECTIONS:
        walk(section, schema["properties"][section])
    return out


def table() -> str:
    return "\n".join(["| key | units | default | range | meaning | tag |", "|---|---|---|---|---|---|", *rows()])


def rewrite(readme: Path) -> str:
    text = readme.read_text()
    pattern = re.compile(r"(## Sections\n\n)\| key \| units .*?\n(?=\n)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"{readme}: no '## Sections' key table found")
    return pattern.sub(lambda m: m.group(1) + table() + "\n", text, count=1)


if __name__ == "__main__":
    path = Path(sys.argv[1] if len(sys.argv) > 1 else "config/README.md")
    path.write_text(rewrite(path))
