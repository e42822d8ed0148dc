"""Full message definitions for MCAP schemas, expanded the way rosbag2 does it.

rosbag2_cpp's LocalMessageDefinitionSource concatenates the .msg text of a type with the text of
every (transitive) dependency, each one preceded by a line of 80 '=' and 'MSG: pkg/Type'.
Dependencies are visited depth first in sorted order and each only once. When the root type has
no .msg (service and action internals), the .idl files are used instead, with 'IDL: ' headers and
the encoding 'ros2idl'. Reproducing the algorithm byte for byte keeps our schemas identical to the
ones `ros2 bag record` writes, so Foxglove and rosbags treat both bags alike.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from snake_record.errors import DefinitionNotFoundError

DELIMITER = "=" * 80 + "\n"
MAX_DEPTH = 50

# Field types in .msg text ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"), as rosbag2 matches them.
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
# Included files in .idl text ("foo_msgs/msg/Bar" in '#include "foo_msgs/msg/Bar.idl"').
_IDL_INCLUDE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_PRIMITIVES = frozenset(
    [
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
    ]
)
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_2 = re.compile(rf"^({_NAME})/({_NAME})$")
_TYPE_3 = re.compile(rf"^({_NAME})/({_NAME})/({_NAME})$")

ShareLookup = Callable[[str], str]


@dataclass(frozen=True)
class MessageDefinition:
    """What goes into an MCAP schema record."""

    name: str  # the ROS type, e.g. "sensor_msgs/msg/JointState"
    encoding: str  # "ros2msg" or "ros2idl"
    text: str


def split_type(type_name: str) -> tuple[str, str, str]:
    """'pkg/Type' or 'pkg/msg/Type' -> (pkg, interface kind, Type)."""
    if m := _TYPE_2.match(type_name):
        return m.group(1), "msg", m.group(2)
    if m := _TYPE_3.match(type_name):
        return m.group(1), m.group(2), m.group(3)
    raise DefinitionNotFoundError(f"not a ROS type name: {type_name!r}")


def msg_dependencies(text: str, package: str) -> set[str]:
    """Non-primitive field types of a .msg text, qualified with the package when bare."""
    deps = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        deps.add(name if "/" in name else f"{package}/{name}")
    return deps


def idl_dependencies(text: str) -> set[str]:
    """The files an IDL definition includes."""
    return {m.group(1) for m in _IDL_INCLUDE.finditer(text)}


def ament_share_lookup(package: str) -> str:
    """The package's share directory from the ament index (AMENT_PREFIX_PATH)."""
    from ament_index_python.packages import (
        PackageNotFoundError,
        get_package_share_directory,
    )

    try:
        return get_package_share_directory(package)
    except PackageNotFoundError as exc:
        raise DefinitionNotFoundError(f"package {package!r} not in the ament index") from exc


class DefinitionSource:
    """Loads and expands message definitions; caches the file texts it has read."""

    def __init__(self, share_lookup: ShareLookup = ament_share_lookup):
        self._share_lookup = share_lookup
        self._texts: dict[tuple[str, str], str] = {}

    def _load(self, type_name: str, ext: str) -> str:
        key = (type_name, ext)
        if key not in self._texts:
            package, kind, name = split_type(type_name)
            path = Path(self._share_lookup(package)) / kind / f"{name}{ext}"
            try:
                self._texts[key] = path.read_text(encoding="utf-8")
            except OSError as exc:
                raise DefinitionNotFoundError(f"no {ext} file for {type_name} ({path})") from exc
        return self._texts[key]

    def _expand(self, root: str, ext: str) -> str:
        seen: set[str] = set()

        def append(type_name: str, depth: int) -> str:
            if depth <= 0:
                raise DefinitionNotFoundError(f"dependencies of {root} nest too deeply")
            text = self._load(type_name, ext)
            if ext == ".msg":
                deps = msg_dependencies(text, split_type(type_name)[0])
            else:
                deps = idl_dependencies(text)
            header = "MSG: " if ext == ".msg" else "IDL: "
            for dep in sorted(deps):
                if dep not in seen:
                    seen.add(dep)
                    text += "\n" + DELIMITER + header + dep + "\n" + append(dep, depth - 1)
            return text

        if ext == ".msg":
            return append(root, MAX_DEPTH)
        return DELIMITER + "IDL: " + root + "\n" + append(root, MAX_DEPTH)

    def _from_type_description(self, root: str) -> str:
        """IDL sections generated from the rosidl type description (.json) of an interface.

        Types that rosidl derives from an action or service (Locomote_FeedbackMessage,
        Trigger_Event, ...) have neither a .msg nor an .idl file; rosbag2 then leaves the schema
        empty and the bag cannot be decoded without the sources. The .json next to the
        interface describes every such type, so we write it out as IDL.
        """
        package, kind, name = split_type(root)
        base = name.split("_", 1)[0]
        path = Path(self._share_lookup(package)) / kind / f"{base}.json"
        try:
            description = json.loads(path.read_text(encoding="utf-8"))["type_description_msg"]
        except (OSError, ValueError, KeyError) as exc:
            raise DefinitionNotFoundError(f"no type description for {root} ({path})") from exc
        types = {t["type_name"]: t for t in description["referenced_type_descriptions"]}
        top = description["type_description"]
        types[top["type_name"]] = top
        if root not in types:
            raise DefinitionNotFoundError(f"{path} does not describe {root}")
        order = [root]
        for type_name in order:  # breadth first over nested types, each once
            for field in types[type_name]["fields"]:
                nested = field["type"]["nested_type_name"]
                if nested and nested not in order:
                    if nested not in types:
                        raise DefinitionNotFoundError(f"{path} does not describe {nested}")
                    order.append(nested)
        return "".join(DELIMITER + "IDL: " + t + "\n" + description_to_idl(types[t]) for t in order)

    def get(self, type_name: str) -> MessageDefinition:
        """The full definition of a type; .msg when there is one, otherwise .idl."""
        try:
            return MessageDefinition(type_name, "ros2msg", self._expand(type_name, ".msg"))
        except DefinitionNotFoundError:
            pass
        try:
            return MessageDefinition(type_name, "ros2idl", self._expand(type_name, ".idl"))
        except DefinitionNotFoundError:
            pass
        try:
            return MessageDefinition(type_name, "ros2idl", self._from_type_description(type_name))
        except DefinitionNotFoundError as exc:
            raise DefinitionNotFoundError(f"no definition for {type_name}: {exc}") from exc


# type_description_interfaces/FieldType ids -> IDL type names (the 1..22 base ids).
_IDL_BASE = {
    2: "int8",
    3: "uint8",
    4: "int16",
    5: "uint16",
    6: "int32",
    7: "uint32",
    8: "int64",
    9: "uint64",
    10: "float",
    11: "double",
    12: "long double",
    13: "char",
    14: "wchar",
    15: "boolean",
    16: "octet",
    17: "string",
    18: "wstring",
    19: "string",
    20: "wstring",
    21: "string",
    22: "wstring",
}
_ARRAY, _BOUNDED_SEQ, _SEQ = 48, 96, 144


def description_to_idl(description: dict) -> str:
    """One IDL module/struct for a type description (fields only; constants are not in it)."""
    package, kind, name = split_type(description["type_name"])
    lines = [f"module {package} {{", f"  module {kind} {{", f"    struct {name} {{"]
    for field in description["fields"]:
        ftype = field["type"]
        type_id = ftype["type_id"]
        base_id = type_id
        for offset in (_SEQ, _BOUNDED_SEQ, _ARRAY):
            if type_id > offset:
                base_id = type_id - offset
                break
        if base_id == 1:
            base = "::".join(split_type(ftype["nested_type_name"]))
        elif base_id in _IDL_BASE:
            base = _IDL_BASE[base_id]
            if base_id in (19, 20, 21, 22) and ftype["string_capacity"]:
                base = f"{base}<{ftype['string_capacity']}>"
        else:
            raise DefinitionNotFoundError(f"unknown field type id {type_id} in {name}")
        field_name = field["name"]
        if type_id > _SEQ:
            lines.append(f"      sequence<{base}> {field_name};")
        elif type_id > _BOUNDED_SEQ:
            lines.append(f"      sequence<{base}, {ftype['capacity']}> {field_name};")
        elif type_id > _ARRAY:
            lines.append(f"      {base} {field_name}[{ftype['capacity']}];")
        else:
            lines.append(f"      {base} {field_name};")
    lines += ["    };", "  };", "};", ""]
    return "\n".join(lines)
