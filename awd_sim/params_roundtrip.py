"""Write a changed vehicle into a copy of its own params file, keeping the file's comments, key order and layout
(ruamel.yaml round trip): what a calibration's ``--apply`` writes is the user's file with new numbers.

Values that differ from the file are replaced in place (a number's end-of-line comment stays with it); keys the
file lacks are appended to their mapping. A plug-in path (``effects.<name>.plugin``, relative to the vehicle
file) is rewritten relative to the new file's folder, so the copy still finds the plug-in.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

from awd_sim.params import Vehicle, load_vehicle, save_vehicle, vehicle_to_dict

__all__ = ["save_vehicle_like_source"]


def _plain(value: Any) -> Any:
    """Python scalars, lists and dicts (numpy floats and tuples are not YAML ruamel can write)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, str):
        return value.item()
    return value


def _merge(node: Any, new: dict, before: dict) -> None:
    """Write into the round-trip mapping ``node`` what changed from ``before`` to ``new`` (nested mappings merged):
    a value the vehicle did not change is left as the file has it, or leaves it out (a loader default)."""
    for key, value in new.items():
        was = before.get(key) if isinstance(before, dict) else None
        if isinstance(value, dict) and isinstance(was, dict):
            if key not in node:
                node[key] = {}
            _merge(node[key], value, was)
        elif value != was or key not in before:
            node[key] = value


def save_vehicle_like_source(veh: Vehicle, path: str | Path) -> Path:
    """Write ``veh`` to ``path`` in the layout of its source file (module doc); without a readable source file,
    as :func:`awd_sim.params.save_vehicle` does."""
    from ruamel.yaml import YAML

    src = Path(veh.source) if veh.source else None
    path = Path(path)
    if src is None or not src.is_file():
        return save_vehicle(veh, path)
    yaml = YAML(typ="rt")
    yaml.preserve_quotes = True
    yaml.width = 4096  # a flow list written over several lines comes out on one (ruamel keeps no breaks in it)
    doc = yaml.load(src.read_text(encoding="utf-8"))
    before = _plain(vehicle_to_dict(load_vehicle(src)))
    new = _plain(vehicle_to_dict(veh))
    _merge(doc, new, before)
    effects = doc["/**"]["ros__parameters"].get("effects") or {}
    for name, entry in new["/**"]["ros__parameters"]["effects"].items():
        if entry.get("plugin") and name in effects:  # relative to the new file's folder
            effects[name]["plugin"] = os.path.relpath(entry["plugin"], path.resolve().parent)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    yaml.dump(doc, buf)
    path.write_text(buf.getvalue(), encoding="utf-8")
    return path
