"""The Bus core (driver side, no ROS) against a real bus_emulator process on a pty."""

from __future__ import annotations

import pytest
from harness import wait_until
from snake_driver.bus import Bus
from snake_driver.driver import open_port
from snake_driver.emulator_client import EmulatorControl
from snake_driver.errors import LinkDown
from snake_driver.framing import BROADCAST_ID
from snake_driver.timing import BusTiming

from snake_driver import protocol as p

pytestmark = pytest.mark.integration

N = 8
IDS = list(range(1, N + 1))
MARGIN_S = 0.05
SETPOINTS = [p.Setpoint(i, 0.2, 1.0, 0.01, 0.013) for i in IDS[:-1]] + [p.Setpoint(N)]


@pytest.fixture
def emulated(graph, tmp_path):
    link, control = str(tmp_path / "bus"), str(tmp_path / "emu.sock")
    graph.start("bus_emulator", "--link", link, "--control", control, "--seed", "3", ros=False)
    wait_until(lambda: (tmp_path / "bus").exists() and (tmp_path / "emu.sock").exists(), 20, "pty")
    port = open_port(link, 1_000_000)
    # A generous margin: these tests count faults, and a loaded CI machine must not add any.
    bus = Bus(port, BusTiming(), reply_margin_s=MARGIN_S, retries=2)
    try:
        yield bus, EmulatorControl(control)
    finally:
        port.close()


def test_a_clean_bus_reads_every_state_without_errors(emulated):
    bus, emu = emulated
    assert [bus.ping(i).module_id for i in IDS] == IDS
    bus.broadcast(p.torque(BROADCAST_ID, True))
    for _ in range(200):
        result = bus.cycle(SETPOINTS, IDS)
        assert result.missing == ()
    s = bus.stats
    assert (s.crc_errors, s.framing_errors) == (0, 0)
    # A loaded machine can delay a reply past the margin; the retry then gets it.
    assert s.timeouts == s.retries
    assert s.replies == N * 200 + N
    assert result.states[1].revolute == pytest.approx(0.2, abs=1e-4)
    assert emu.stats()["rx_errors"] == 0


def test_injected_corruption_is_all_counted_on_both_sides(emulated):
    bus, emu = emulated
    bus.broadcast(p.torque(BROADCAST_ID, True))
    emu.faults(corrupt_rate=0.01)
    for _ in range(400):
        result = bus.cycle(SETPOINTS, IDS)
        for module_id, state in result.states.items():
            assert module_id in IDS and abs(state.revolute) <= 0.2 + 1e-4
    emu.faults(corrupt_rate=0.0)
    bus.cycle(SETPOINTS, IDS)
    stats = emu.stats()
    s = bus.stats
    assert stats["corrupted_replies"] > 100
    # Every corrupt reply fails its check, so the state it carried is missing.
    assert s.timeouts >= stats["corrupted_replies"]
    # Errors only come from corruption: at most one per hit byte beyond one per frame.
    assert 0 < s.bad_frames <= stats["corrupted_bytes_to_driver"] + stats["corrupted_replies"]
    # The modules reject every corrupt request (less at most 2 merged with a
    # neighbour when both delimiters between them were hit, p = 1e-4 per pair).
    hit, hit_bytes = stats["corrupted_frames_to_modules"], stats["corrupted_bytes_to_modules"]
    assert hit > 20
    assert hit - 2 <= stats["rx_errors"] <= hit + hit_bytes


def test_dropped_bytes_are_survived(emulated):
    bus, emu = emulated
    emu.faults(drop_rate=0.01)
    for _ in range(200):
        bus.cycle(SETPOINTS, IDS)
    emu.faults(drop_rate=0.0)
    assert bus.cycle(SETPOINTS, IDS).missing == ()
    assert bus.stats.bad_frames > 0 and bus.stats.timeouts > 0


def test_a_silent_module_costs_the_others_nothing(emulated):
    bus, emu = emulated
    emu.faults(silent=[3])
    result = bus.cycle(SETPOINTS, IDS)
    assert result.missing == (3,)
    assert sorted(result.states) == [i for i in IDS if i != 3]
    # One timeout in the sync read, then each unicast retry.
    assert bus.stats.timeouts == 1 + bus.retries
    assert bus.stats.module(3).retries == bus.retries
    emu.faults(silent=[])
    assert bus.cycle(SETPOINTS, IDS).missing == ()


def test_late_replies_time_out_and_are_never_taken_for_later_ones(emulated):
    bus, emu = emulated
    bus.retries = 0
    emu.faults(latency_ms=MARGIN_S * 3e3)  # well beyond the margin
    result = bus.cycle(SETPOINTS, IDS)
    assert set(result.missing) == set(IDS) and bus.stats.timeouts == N
    emu.faults(latency_ms=0.0)
    state_frame = 27  # wire bytes of one state reply
    wait_until(lambda: bus.port.in_waiting >= N * state_frame, 5, "the late replies")
    result = bus.cycle(SETPOINTS, IDS)
    assert result.missing == ()
    assert bus.stats.stray_frames == N  # the late ones: counted, never used


def test_unplug_raises_link_down(emulated):
    bus, emu = emulated
    bus.cycle(SETPOINTS, IDS)
    emu.unplug()
    with pytest.raises(LinkDown):
        for _ in range(10):
            bus.cycle(SETPOINTS, IDS)


def test_a_socket_url_reaches_the_same_bus(graph, tmp_path):
    """driver.port may be any pyserial URL: here socket:// to a TCP bridge onto the pty
    (what a networked serial server or `ser2net` provides)."""
    import select
    import socket
    import threading

    link = str(tmp_path / "bus")
    graph.start("bus_emulator", "--link", link, ros=False)
    wait_until(lambda: (tmp_path / "bus").exists(), 20, "pty")
    server = socket.create_server(("127.0.0.1", 0))
    stop = threading.Event()

    def bridge():
        conn, _ = server.accept()
        tty = open_port(link, 1_000_000)
        try:
            while not stop.is_set():
                ready, _, _ = select.select([conn, tty.fileno()], [], [], 0.05)
                if conn in ready:
                    data = conn.recv(4096)
                    if not data:
                        return
                    tty.write(data)
                if tty.fileno() in ready:
                    conn.sendall(tty.read(tty.in_waiting or 1))
        finally:
            tty.close()
            conn.close()

    thread = threading.Thread(target=bridge, daemon=True)
    thread.start()
    port = open_port(f"socket://127.0.0.1:{server.getsockname()[1]}", 1_000_000)
    try:
        bus = Bus(port, BusTiming(), reply_margin_s=0.05)
        assert [bus.ping(i).module_id for i in IDS] == IDS
        assert bus.cycle(SETPOINTS, IDS).missing == ()
    finally:
        port.close()
        stop.set()
        thread.join(5)
        server.close()


def test_the_emulator_paces_bytes_at_its_baud_rate(graph, tmp_path):
    """No cycle can come back sooner than its bytes take on the wire at 115200 baud."""
    link = str(tmp_path / "bus")
    graph.start("bus_emulator", "--link", link, "--baud", "115200", ros=False)
    wait_until(lambda: (tmp_path / "bus").exists(), 20, "pty")
    timing = BusTiming(baud=115_200)
    port = open_port(link, 115_200)
    try:
        bus = Bus(port, timing, reply_margin_s=MARGIN_S)
        # Setpoint frame + request + return delay + 8 slots, less the guard after the last.
        floor = timing.cycle_time(N) - timing.guard_bytes * timing.byte_time
        for _ in range(5):
            result = bus.cycle(SETPOINTS, IDS)
            assert result.missing == ()
            assert result.rtt >= floor
    finally:
        port.close()
