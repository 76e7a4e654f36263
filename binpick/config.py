"""Configuration: JSON files under ``config/`` (or a user's file) plus ``--set a.b=value`` overrides.

The one owner of how configuration is found, read and overridden; each domain turns the resulting
dict into its own dataclass.
"""
from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

from binpick.errors import ConfigError

REPO_ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO_ROOT / "config"


def config_path(name: str) -> Path:
    """Path of a file shipped in ``config/`` (e.g. ``"grippers/parallel_jaw.json"``)."""
    path = CONFIG_DIR / name
    if not path.is_file():
        raise ConfigError(f"no configuration file {name!r} in {CONFIG_DIR}")
    return path


def load_json(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_absolute() and not path.is_file():
        path = CONFIG_DIR / path
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read configuration {path}: {exc.strerror}") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}:{exc.lineno}:{exc.colno}: not valid JSON: {exc.msg}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be an object")
    return data


def apply_overrides(config: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Return a copy of ``config`` with ``a.b.c=value`` overrides applied (value parsed as JSON, else a string)."""
    out = copy.deepcopy(config)
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"override {item!r} must look like key.sub=value")
        dotted, raw = item.split("=", 1)
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        node = out
        parts = dotted.split(".")
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"override {item!r}: {part!r} is not a section")
            node = child
        node[parts[-1]] = value
    return out


def merged(defaults: dict[str, Any], path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = ()) -> dict[str, Any]:
    """Defaults, then a file's values on top, then the overrides; unknown top-level keys are an error."""
    config = copy.deepcopy(defaults)
    if path is not None:
        for key, value in load_json(path).items():
            if key not in defaults:
                raise ConfigError(f"{path}: unknown setting {key!r} (known: {', '.join(sorted(defaults))})")
            config[key] = value
    config = apply_overrides(config, overrides)
    unknown = set(config) - set(defaults)
    if unknown:
        raise ConfigError(f"unknown setting(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(defaults))})")
    return config
