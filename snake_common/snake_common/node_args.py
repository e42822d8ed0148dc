"""Command lines for node processes: `--ros-args` with parameters and remaps."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from typing import Any

# Plain YAML scalars that stay strings; anything else is quoted ("-", "1e5", "on", "a: b").
_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_./]*")
_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "y", "n", "null", "nan", "inf"}


def _yaml_char(c: str) -> str:
    """c inside a YAML double-quoted scalar: printable as is, the rest as an escape."""
    if c in '"\\':
        return "\\" + c
    if c.isprintable() and c not in "\u2028\u2029":
        return c
    code = ord(c)
    return (
        f"\\x{code:02x}"
        if code < 0x100
        else f"\\u{code:04x}"
        if code < 0x10000
        else f"\\U{code:08x}"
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
        if _PLAIN.fullmatch(value) and value.lower() not in _YAML_WORDS:
            return value
        return '"' + "".join(_yaml_char(c) for c in value) + '"'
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
