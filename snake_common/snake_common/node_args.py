"""Command lines for node processes: `--ros-args` with parameters and remaps."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from typing import Any

_LOOKS_TYPED = re.compile(
    r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|true|false|True|False|\.nan|null|~"
)


def format_param(value: Any) -> str:
    """value in the YAML form rcl's `-p name:=value` parses back to the same type."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ".nan"
        text = repr(value)
        # YAML reads "1e+16" as a string; "1.0e+16" is a float everywhere.
        return text.replace("e", ".0e") if "e" in text and "." not in text else text
    if isinstance(value, str):
        # A string that YAML would read as a number, bool or null stays a string.
        return f"'{value}'" if value == "" or _LOOKS_TYPED.fullmatch(value) else value
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(format_param(v) for v in value) + "]"
    return str(value)


def ros_arguments(
    params: Mapping[str, Any] | None = None,
    ros_args: Iterable[str] = (),
    name: str | None = None,
    namespace: str | None = None,
    remaps: Iterable[str] = (),
) -> list[str]:
    """`--ros-args -p name:=value ... -r from:=to ...` (empty when nothing to pass)."""
    out: list[str] = []
    for key, value in (params or {}).items():
        out += ["-p", f"{key}:={format_param(value)}"]
    if name:
        out += ["-r", f"__node:={name}"]
    if namespace:
        out += ["-r", f"__ns:={namespace}"]
    for remap in remaps:
        out += ["-r", remap]
    out += list(ros_args)
    return ["--ros-args", *out] if out else []
