"""Find presets by name (the packaged copy of ``presets/``) or by path to a user's TOML file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .config import Config, ConfigError, make, printable, quality_keys, read_toml, resolve

_HERE = Path(__file__).resolve().parent


def preset_dir() -> Path:
    """Installed wheels carry ``taichi_drops/presets``; a source checkout has ``presets/``."""
    packaged = _HERE / "presets"
    return packaged if packaged.is_dir() else _HERE.parent / "presets"


def names() -> list[str]:
    return sorted(p.stem for p in preset_dir().glob("*.toml"))


def describe() -> list[tuple[str, str]]:
    out = []
    for n in names():
        data = file_keys(n)
        out.append((n, printable(str(data.get("description", "")))))
    return out


def file_keys(name_or_path: str) -> dict[str, Any]:
    """The config keys a preset or TOML file sets, by flat name (checked by :func:`make`)."""
    return {resolve(k)[0]: v for k, v in read_toml(path_of(name_or_path)).items()}


def path_of(name_or_path: str) -> Path:
    """The TOML file of a preset name, or a user's path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ConfigError(f"preset: no such file {name_or_path!r}")
        return p
    f = preset_dir() / f"{name_or_path}.toml"
    if not f.is_file():
        raise ConfigError(f"preset: unknown preset {name_or_path!r}; choose one of "
                          f"{', '.join(names())} or give a path to a .toml file")
    return f


def load(name_or_path: str, **overrides) -> Config:
    """A preset by name, or a TOML file by path, with ``overrides`` on top.

    Precedence, lowest first: the defaults, the quality level's resolution and box
    (config.QUALITY; the level from the file, or draft), the file, the overrides. A quality
    level given in ``overrides`` (``--quality paper``) wins over the file's own box and
    resolution (a preset's draft box is not the paper's).
    """
    data = file_keys(name_or_path)
    over = {resolve(k)[0]: v for k, v in overrides.items()}
    merged = {**data, **over}
    quality = str(merged.get("quality", "draft"))
    try:
        delta = float(merged.get("delta", Config().delta))
    except (TypeError, ValueError):
        delta = Config().delta  # make() reports the bad value below
    keys = quality_keys(quality, delta) if 0.0 < delta <= 1.0 else {}
    if "quality" in over:  # asked for explicitly: the level wins over the file's box etc.
        return make(**{**data, **keys, **over})
    return make(**{**keys, **merged})
