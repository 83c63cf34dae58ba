"""The capture pipeline's description files (rig manifests, sessions, tiles): YAML or JSON."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["read_spec_file"]


def read_spec_file(path, what: str):
    """The parsed file (JSON by its suffix, YAML otherwise).

    Raises
    ------
    ValueError
        An unreadable or malformed file: "PATH: not a readable WHAT (why)".
    """
    import yaml

    path = Path(path)
    try:
        text = path.read_text()
        return json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, yaml.YAMLError) as error:
        raise ValueError(f"{path}: not a readable {what} ({error})") from None
