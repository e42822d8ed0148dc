"""Which graph topics the live view offers its clients, and which it subscribes to.

A topic is offered (advertised as a Foxglove channel) while it has a publisher, a single type
and is wanted by the selection (the recorder's rules, snake_record.selection); it is withdrawn
when its last publisher leaves or its type changes, and offered again when one comes back. A
topic refused once (several types, no definition) is not retried until its types change.

Subscriptions are lazy, as in foxglove_bridge: the live view subscribes to an offered topic only
while a client watches its channel, so an unwatched graph costs it nothing but the graph polls.
The topic that drives the server time (/clock) is always subscribed while offered.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

from snake_record.selection import TopicSelection

CLOCK_TOPIC = "/clock"


class LiveViewError(Exception):
    """A configuration the live view cannot run with (the port is taken, a bad address)."""


@dataclass(frozen=True)
class GraphTopic:
    """One topic as a graph poll sees it."""

    name: str
    types: tuple[str, ...]
    publishers: int


@dataclass
class Plan:
    """What one graph poll asks the node to change."""

    offer: list[tuple[str, str]] = field(default_factory=list)  # (topic, type) to advertise
    withdraw: list[str] = field(default_factory=list)  # offered topics to unadvertise


class TopicBook:
    """The live view's record of offered and refused topics; the node applies its plans."""

    def __init__(self, selection: TopicSelection):
        self.selection = selection
        self.offered: dict[str, str] = {}  # topic -> its one type
        self._refused: dict[str, tuple[str, ...]] = {}  # topic -> the types it was refused for

    def plan(self, graph: Iterable[GraphTopic]) -> Plan:
        """Topics to offer and to withdraw, given the graph as it is now.

        Topics that need a decision but turn out unusable (several types) are refused here;
        the node refuses those whose definition it cannot find with refuse().
        """
        plan = Plan()
        seen = set()
        for topic in graph:
            seen.add(topic.name)
            offered_type = self.offered.get(topic.name)
            if offered_type is not None:
                if topic.publishers == 0 or topic.types != (offered_type,):
                    plan.withdraw.append(topic.name)
                continue
            if topic.publishers == 0 or not self.selection.wants(topic.name):
                continue
            if self._refused.get(topic.name) == topic.types:
                continue
            self._refused.pop(topic.name, None)
            if len(topic.types) != 1:
                self.refuse(topic.name, topic.types)
                continue
            plan.offer.append((topic.name, topic.types[0]))
        plan.withdraw += [name for name in self.offered if name not in seen]
        return plan

    def offer(self, topic: str, type_name: str) -> None:
        """A topic is offered with a type."""
        self.offered[topic] = type_name

    def withdraw(self, topic: str) -> None:
        """A topic is offered no more."""
        self.offered.pop(topic, None)

    def refuse(self, topic: str, types: tuple[str, ...]) -> None:
        """Do not offer topic again while it has these types."""
        self._refused[topic] = tuple(types)

    def subscriptions(
        self, watched: set[str], subscribed: set[str], always: Iterable[str] = (CLOCK_TOPIC,)
    ) -> tuple[set[str], set[str]]:
        """(to subscribe, to unsubscribe): offered topics a client watches, plus `always`."""
        wanted = (set(watched) | set(always)) & set(self.offered)
        return wanted - subscribed, subscribed - wanted
