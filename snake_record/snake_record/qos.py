"""QoS profiles as rosbag2 stores them, and rosbag2's rules for adapting them.

Version 9 of the metadata writes policies by name ("keep_last", "reliable") and durations as
{sec, nsec}; the MCAP channel metadata `offered_qos_profiles` holds the same list as a YAML
string. Infinite durations are RMW_DURATION_INFINITE = 2**63 - 1 ns = {9223372036, 854775807}.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import yaml

from snake_record.errors import BagReadError

INFINITE_NS = 2**63 - 1
DEFAULT_DEPTH = 10  # rmw_qos_profile_default.depth, rosbag2's default history

HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
LIVELINESS = (
    "system_default",
    "automatic",
    "deprecated",
    "manual_by_topic",
    "unknown",
    "best_available",
)


@dataclass(frozen=True)
class Qos:
    """One QoS profile; policy values are rmw's lower-case names, durations integer ns."""

    history: str = "keep_last"
    depth: int = DEFAULT_DEPTH
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = "system_default"
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self):
        for value, allowed in (
            (self.history, HISTORY),
            (self.reliability, RELIABILITY),
            (self.durability, DURABILITY),
            (self.liveliness, LIVELINESS),
        ):
            if value not in allowed:
                raise ValueError(f"QoS policy {value!r} is not one of {allowed}")
        if self.depth < 0:
            raise ValueError(f"QoS depth {self.depth} < 0")

    def to_dict(self) -> dict:
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": self.avoid_ros_namespace_conventions,
        }

    @classmethod
    def from_dict(cls, data: dict) -> Qos:
        """Parse a version 9 entry (also accepts the integer enums of version <= 8)."""
        try:
            return cls(
                history=_policy(data["history"], HISTORY),
                depth=int(data.get("depth", 0)),
                reliability=_policy(data["reliability"], RELIABILITY),
                durability=_policy(data["durability"], DURABILITY),
                deadline_ns=_ns(data["deadline"]),
                lifespan_ns=_ns(data["lifespan"]),
                liveliness=_policy(data["liveliness"], LIVELINESS),
                liveliness_lease_duration_ns=_ns(data["liveliness_lease_duration"]),
                avoid_ros_namespace_conventions=bool(data["avoid_ros_namespace_conventions"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise BagReadError(f"invalid QoS profile {data!r}: {exc}") from exc


def _duration(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _ns(data: dict) -> int:
    ns = int(data["sec"]) * 1_000_000_000 + int(data["nsec"])
    # Foxy-era "infinity" values mean infinite (rosbag2 qos.cpp does the same translation).
    if ns >= INFINITE_NS or (int(data["sec"]), int(data["nsec"])) in {
        (0x7FFFFFFF, 0xFFFFFFFF),
        (0x7FFFFFFF, 0x7FFFFFFF),
    }:
        return INFINITE_NS
    return ns


def _policy(value, names: tuple[str, ...]) -> str:
    if isinstance(value, int):
        return names[value] if 0 <= value < len(names) else "unknown"
    value = str(value).lower()
    if value not in names:
        raise ValueError(f"unknown policy {value!r}")
    return value


def dump_profiles(profiles: list[Qos]) -> str:
    """The `offered_qos_profiles` channel metadata string (a YAML list, as rosbag2 writes it)."""
    if not profiles:
        return ""
    return yaml.safe_dump([p.to_dict() for p in profiles], sort_keys=False)


def load_profiles(data) -> list[Qos]:
    """Profiles from channel metadata (YAML string) or metadata.yaml (list, or string <= v8)."""
    if not data:
        return []
    if isinstance(data, str):
        try:
            data = yaml.safe_load(data)
        except yaml.YAMLError as exc:
            raise BagReadError(f"offered_qos_profiles is not YAML: {exc}") from exc
    if not isinstance(data, list):
        raise BagReadError(f"offered_qos_profiles is not a list: {data!r}")
    return [Qos.from_dict(item) for item in data]


def adapt_request_to_offers(offers: list[Qos]) -> Qos:
    """The subscription profile rosbag2 uses for a set of publishers.

    Reliable only if every publisher is reliable, transient local only if every publisher is;
    otherwise the less strict policy, so that the recorder connects to all of them. Deadline
    and liveliness stay unspecified (they do not affect delivery), history is the default.
    """
    if not offers:
        return Qos()
    reliable = all(o.reliability == "reliable" for o in offers)
    latched = all(o.durability == "transient_local" for o in offers)
    return Qos(
        reliability="reliable" if reliable else "best_effort",
        durability="transient_local" if latched else "volatile",
    )


def adapt_offer_to_recorded_offers(profiles: list[Qos]) -> Qos:
    """The publisher profile rosbag2's player offers for the recorded publishers' profiles.

    When all recorded profiles agree on the policies that affect compatibility (everything but
    history and lifespan), that profile with the default history; otherwise the default.
    """
    if not profiles:
        return Qos()
    ref = profiles[0]

    def key(p: Qos):
        return (
            p.reliability,
            p.durability,
            p.deadline_ns,
            p.liveliness,
            p.liveliness_lease_duration_ns,
        )

    if all(key(p) == key(ref) for p in profiles):
        return replace(ref, history="keep_last", depth=DEFAULT_DEPTH)
    return Qos()
