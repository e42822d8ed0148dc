"""snake_common.robot_peers: the other publishers of the robot's measurements."""

from __future__ import annotations

from collections import Counter
from types import SimpleNamespace

from hypothesis import given
from hypothesis import strategies as st
from snake_common.robot_peers import ROBOT_TOPIC, RobotPeers, full_name

ME = ("kinematic_sim", "/snake")
NODES = st.sampled_from([ME, ("bus_driver", "/snake"), ("player", "/snake"),
                         ("kinematic_sim", "/other"), ("probe", "/")])  # fmt: skip


class Log:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(("warning", text))

    def info(self, text):
        self.lines.append(("info", text))


def endpoints(*nodes):
    return [SimpleNamespace(node_name=n, node_namespace=ns) for n, ns in nodes]


@given(st.lists(NODES, max_size=6))
def test_the_others_are_every_publisher_but_one_of_this_node(publishers):
    peers = RobotPeers(full_name(*ME))
    peers.update(publishers)
    expected = Counter(full_name(*p) for p in publishers)
    expected[full_name(*ME)] -= 1
    assert Counter(peers.others) == +expected
    assert bool(peers.message()) == bool(peers.others)


def test_a_second_node_of_the_same_name_counts():
    # a second kinematic_sim started with the defaults has this node's full name
    peers = RobotPeers("/snake/kinematic_sim")
    peers.update([ME, ME])
    assert peers.others == ("/snake/kinematic_sim",)
    assert peers.message().startswith(f"another node publishes {ROBOT_TOPIC}: /snake/kinematic_sim")


def test_a_change_is_logged_once_each_way():
    peers, log = RobotPeers("/snake/kinematic_sim"), Log()
    assert not peers.check(endpoints(ME), log)  # alone, as at the start: nothing said
    assert peers.check(endpoints(ME, ("bus_driver", "/snake")), log)
    assert not peers.check(endpoints(("bus_driver", "/snake"), ME), log)  # the same others
    assert peers.value() == "/snake/bus_driver"
    assert peers.check(endpoints(ME), log)
    assert [level for level, _ in log.lines] == ["warning", "info"]
    assert "/snake/bus_driver" in log.lines[0][1]
    assert log.lines[1][1] == f"no other node publishes {ROBOT_TOPIC} any more"
    assert peers.message() == "" and peers.value() == ""


def test_before_this_node_publishes_it_is_not_its_own_peer():
    # bus_driver publishes only from configure on: a sim then is the other one
    peers = RobotPeers("/snake/bus_driver")
    peers.update([ME])
    assert peers.others == ("/snake/kinematic_sim",)
