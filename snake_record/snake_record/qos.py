"""QoS profiles as rosbag2 stores them, and rosbag2's rules for adapting them.

Version 9 of the metadata writes policies by name ("keep_last", "reliable") and durations as
{sec, nsec}; the MCAP channel metadata `offered_qos_profiles` holds the same list as a YAML
string. Infinite durations are RMW_DURATION_INFINITE = 2**63 - 1 ns = {9223372036, 854775807}.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum

import yaml
from snake_common.params import names

from snake_record.errors import BagReadError

INFINITE_NS = 2**63 - 1
DEFAULT_DEPTH = 10  # rmw_qos_profile_default.depth, rosbag2's default history


# rmw's policy names, in the order of rosbag2's integer enums (metadata version <= 8),
# which from_dict indexes; the values are what version 9 writes.
class History(StrEnum):
    """QoS history policy."""

    SYSTEM_DEFAULT = "system_default"
    KEEP_LAST = "keep_last"
    KEEP_ALL = "keep_all"
    UNKNOWN = "unknown"


class Reliability(StrEnum):
    """QoS reliability policy."""

    SYSTEM_DEFAULT = "system_default"
    RELIABLE = "reliable"
    BEST_EFFORT = "best_effort"
    UNKNOWN = "unknown"
    BEST_AVAILABLE = "best_available"


class Durability(StrEnum):
    """QoS durability policy."""

    SYSTEM_DEFAULT = "system_default"
    TRANSIENT_LOCAL = "transient_local"
    VOLATILE = "volatile"
    UNKNOWN = "unknown"
    BEST_AVAILABLE = "best_available"


class Liveliness(StrEnum):
    """QoS liveliness policy."""

    SYSTEM_DEFAULT = "system_default"
    AUTOMATIC = "automatic"
    DEPRECATED = "deprecated"
    MANUAL_BY_TOPIC = "manual_by_topic"
    UNKNOWN = "unknown"
    BEST_AVAILABLE = "best_available"


HISTORY = names(History)
RELIABILITY = names(Reliability)
DURABILITY = names(Durability)
LIVELINESS = names(Liveliness)


@dataclass(frozen=True)
class Qos:
    """One QoS profile; policies are given as rmw's lower-case names or members (and
    held as members), durations in integer ns."""

    history: History = History.KEEP_LAST
    depth: int = DEFAULT_DEPTH
    reliability: Reliability = Reliability.RELIABLE
    durability: Durability = Durability.VOLATILE
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: Liveliness = Liveliness.SYSTEM_DEFAULT
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self):
        policies = (
            ("history", History),
            ("reliability", Reliability),
            ("durability", Durability),
            ("liveliness", Liveliness),
        )
        for name, allowed in policies:
            if getattr(self, name) not in names(allowed):
                raise ValueError(
                    f"QoS policy {getattr(self, name)!r} is not one of {names(allowed)}"
                )
        if self.depth < 0:
            raise ValueError(f"QoS depth {self.depth} < 0")
        for name, allowed in policies:  # members, whether given as members or names
            object.__setattr__(self, name, allowed(getattr(self, name)))

    def to_dict(self) -> dict:
        """The version 9 metadata entry (plain strings, so yaml.safe_dump takes it)."""
        return {
            "history": self.history.value,
            "depth": self.depth,
            "reliability": self.reliability.value,
            "durability": self.durability.value,
            "deadline": _duration(self.deadline_ns),
            "lifespan": _duration(self.lifespan_ns),
            "liveliness": self.liveliness.value,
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


def _policy(value, allowed: tuple[str, ...]) -> str:
    if isinstance(value, int):
        return allowed[value] if 0 <= value < len(allowed) else "unknown"
    value = str(value).lower()
    if value not in allowed:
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
    reliable = all(o.reliability == Reliability.RELIABLE for o in offers)
    latched = all(o.durability == Durability.TRANSIENT_LOCAL for o in offers)
    return Qos(
        reliability=Reliability.RELIABLE if reliable else Reliability.BEST_EFFORT,
        durability=Durability.TRANSIENT_LOCAL if latched else Durability.VOLATILE,
    )


def compatible(request: Qos, offer: Qos) -> bool:
    """Whether a publisher's offer reaches a subscription's request: not when a reliable
    request meets a best-effort offer, or a transient-local one a volatile offer (the
    pairs the recorder warns about; DDS matches neither)."""
    return not (
        (
            request.reliability == Reliability.RELIABLE
            and offer.reliability == Reliability.BEST_EFFORT
        )
        or (
            request.durability == Durability.TRANSIENT_LOCAL
            and offer.durability == Durability.VOLATILE
        )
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
        return replace(ref, history=History.KEEP_LAST, depth=DEFAULT_DEPTH)
    return Qos()
