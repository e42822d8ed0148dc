"""The bus emulator's control commands: one set (Command) for the emulator and its client.

Emulator.command is called directly (no socket, no pty but the one replug opens): what
is tested is the dispatch of a request line, which the socket only carries.
"""

from __future__ import annotations

import json

import pytest
from snake_common.params import ROBOT, resolve
from snake_driver.emulator import Emulator, parse_args
from snake_driver.emulator_client import Command, EmulatorControl


@pytest.fixture
def emulator():
    emu = Emulator(parse_args([]), resolve({}, ROBOT))
    yield emu
    emu.close()


def ask(emu: Emulator, cmd: str, **fields) -> dict:
    return emu.command(json.dumps({"cmd": cmd, **fields}).encode())


@pytest.mark.parametrize("cmd", list(Command), ids=str)
def test_the_emulator_answers_every_command_of_its_client(emulator, cmd):
    reply = ask(emulator, cmd)
    assert reply["ok"], reply


def test_an_unknown_command_is_refused_by_the_emulator_and_not_sent_by_the_client(emulator):
    reply = ask(emulator, "reboot_everything")
    assert not reply["ok"] and "unknown command 'reboot_everything'" in reply["error"]
    # the client refuses it before connecting: the socket path does not even exist
    with pytest.raises(ValueError, match="reboot_everything"):
        EmulatorControl("/nonexistent/snake_bus.sock").request("reboot_everything")


def test_an_unknown_fault_is_refused_and_changes_no_fault(emulator):
    before = ask(emulator, Command.FAULTS)["faults"]
    reply = ask(emulator, Command.FAULTS, drop_rate=0.5, flood_rate=1.0)
    assert not reply["ok"] and "flood_rate" in reply["error"]
    assert ask(emulator, Command.FAULTS)["faults"] == before


def test_a_fault_out_of_range_is_refused_and_changes_no_fault(emulator):
    before = ask(emulator, Command.FAULTS)["faults"]
    reply = ask(emulator, Command.FAULTS, latency_ms=5.0, corrupt_rate=1.5)
    assert not reply["ok"] and "corrupt_rate" in reply["error"]
    assert ask(emulator, Command.FAULTS)["faults"] == before
    assert ask(emulator, Command.FAULTS, drop_rate=0.25)["faults"]["drop_rate"] == 0.25
