"""The Foxglove layout in docs/: every panel placed, every message path a real topic and field.

Topics and types come from the design's topic table (docs/design.md), fields from the message
classes, joint indices from the shared joint naming: a renamed topic or field, or a reordered
joint list, fails here instead of leaving an empty plot in Foxglove.
"""

from __future__ import annotations

import importlib
import json
import re

from snake_common.params import SHARED, joint_names

LAYOUT = "docs/foxglove/snake_layout.json"
PATH = re.compile(r"^(/[\w/]+)((?:\.\w+(?:\[\d+\])?)+)$")


def design_topics(repo) -> dict[str, str]:
    """'/snake/joint_states' -> 'sensor_msgs/JointState', from docs/design.md's topic table."""
    text = (repo / "docs" / "design.md").read_text()
    table = text.split("## Topics", 1)[1].split("\n## ", 1)[0]
    topics = {}
    for row in re.findall(r"^\| (/?\w+) \| (\w+/\w+) \|", table, re.M):
        name, type_name = row
        topics[name if name.startswith("/") else f"/snake/{name}"] = type_name
    return topics


def message_class(type_name: str):
    package, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def panels(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    return panels(node["first"]) + panels(node["second"])


def resolve(type_name: str, fields: str) -> str:
    """The ROS type of the last field of '.a.b[2].c' on type_name; AssertionError if absent."""
    cls = message_class(type_name)
    field_type = ""
    for part in fields.strip(".").split("."):
        name = part.split("[")[0]
        types = cls.get_fields_and_field_types()
        assert name in types, f"{cls.__name__} has no field {name}"
        field_type = types[name]
        element = re.sub(r"^sequence<(.+?)(?:, \d+)?>$|\[\d*\]$", r"\1", field_type)
        if "/" in element:
            cls = message_class(element)
    return field_type


def test_the_layout_places_every_panel_it_configures(repo):
    layout = json.loads((repo / LAYOUT).read_text())
    placed = panels(layout["layout"])
    assert sorted(placed) == sorted(layout["configById"])
    kinds = {p.split("!")[0] for p in placed}
    assert {"3D", "Plot", "StateTransitions", "DiagnosticSummary"} <= kinds


def test_every_message_path_is_a_design_topic_and_a_field_of_its_type(repo):
    layout = json.loads((repo / LAYOUT).read_text())
    topics = design_topics(repo)
    assert topics["/snake/joint_states"] == "sensor_msgs/JointState"
    names = joint_names(next(s.default for s in SHARED if s.name == "robot.module_count"))
    seen = set()
    for panel_id, config in layout["configById"].items():
        for series in config.get("paths", []):
            match = PATH.match(series["value"])
            assert match, f"{panel_id}: {series['value']!r} is not a message path"
            topic, fields = match.groups()
            assert topic in topics, f"{panel_id}: {topic} is not in the design's topic table"
            field_type = resolve(topics[topic], fields)
            assert field_type in ("double", "float", "uint8", "uint32", "sequence<double>")
            seen.add(topic)
            index = re.search(r"position\[(\d+)\]", fields)
            if index:  # 'rev_4 command' plots the position of joint rev_4
                assert series["label"].split()[0] == names[int(index.group(1))], series
    assert {"/snake/joint_commands", "/snake/joint_states", "/snake/gait_state"} <= seen
    assert "/snake/head_range" in seen
    three_d = layout["configById"]["3D!pipe"]
    assert three_d["followTf"] == "pipe"
    assert set(three_d["topics"]) == {"/snake/markers"}
    assert layout["configById"]["DiagnosticSummary!diagnostics"]["topicToRender"] == "/diagnostics"
