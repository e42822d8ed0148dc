"""snake_common.dds_profile: every node process starts Fast DDS with the stack's profile
(a writer waits up to 1 s, not 100 ms, e.g. for a service client's reader before
answering), unless the user has a profile of their own or runs another RMW."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from snake_common import dds_profile

TOOL = Path(__file__).resolve().parent / "tools" / "blocked_writer.py"


def test_the_stacks_profile_is_set_when_the_user_has_none(tmp_path):
    profile = tmp_path / "p.xml"
    profile.write_text("<profiles/>")
    env = {}
    assert dds_profile.apply(env, lambda: profile) == str(profile)
    assert env == {dds_profile.VARIABLE: str(profile)}
    env = {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}
    assert dds_profile.apply(env, lambda: profile) == str(profile)


@pytest.mark.parametrize(
    "env",
    [
        {"FASTRTPS_DEFAULT_PROFILES_FILE": "/lab/own.xml"},
        {"FASTDDS_DEFAULT_PROFILES_FILE": "/lab/own.xml"},
        {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},
    ],
)
def test_a_users_own_profile_or_another_rmw_is_left_alone(tmp_path, env):
    profile = tmp_path / "p.xml"
    profile.write_text("<profiles/>")
    before = dict(env)
    assert dds_profile.apply(env, lambda: profile) is None
    assert env == before


def test_no_installed_profile_changes_nothing(tmp_path):
    def missing():
        raise LookupError("snake_common")

    env = {}
    assert dds_profile.apply(env, missing) is None
    assert dds_profile.apply(env, lambda: tmp_path / "absent.xml") is None
    assert env == {}


def test_the_installed_profile_sets_a_writers_blocking_time_to_one_second():
    """Through Fast DDS itself: a reliable KEEP_ALL writer whose reader is stopped
    blocks for its max_blocking_time before the publish fails, 1 s with the stack's
    profile against Fast DDS's default 0.1 s in a process without it."""
    env = {k: v for k, v in os.environ.items() if "PROFILES_FILE" not in k}

    def blocked(mode: str) -> float:
        out = subprocess.run(
            [sys.executable, str(TOOL), mode], env=env, capture_output=True, text=True,
            timeout=60,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr[-2000:]
        return float(out.stdout.split()[-1])

    # Lower bounds are what a loaded machine cannot fake (it only adds to a wait).
    assert blocked("default") < 0.6
    assert blocked("stack") >= 0.95
