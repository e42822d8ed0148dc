"""recover: a bag cut off anywhere gives back everything up to the last flush."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from snake_record.bag import read_messages, scan_file
from snake_record.errors import BagReadError
from snake_record.metadata import read_metadata, write_metadata
from snake_record.recover import recover
from test_record_writer import joint_state, new_writer, rosbags_messages, write_series

BATCHES = 6
PER_BATCH = 25


@pytest.fixture(scope="module")
def flushed_bag(tmp_path_factory) -> tuple[Path, list[tuple[int, bytes]], list[int]]:
    """A bag left open after flushes: (dir, messages, file size after each flush)."""
    bag = tmp_path_factory.mktemp("flushed") / "cut"
    writer = new_writer(bag, chunk_size=1 << 20)
    sent, flushed_at = [], []
    for batch in range(BATCHES):
        sent += write_series(writer, PER_BATCH, t0=10**9 * (batch + 1))
        writer.flush()
        flushed_at.append((bag / "cut_0.mcap").stat().st_size)
    # Copy the file as a crash would leave it (no summary, no footer), then finish it.
    snapshot = (bag / "cut_0.mcap").read_bytes()
    writer.close()
    (bag / "cut_0.mcap").write_bytes(snapshot)
    (bag / "metadata.yaml").unlink()
    return bag, sent, flushed_at


def cut_copy(src: Path, dst: Path, size: int) -> Path:
    dst.mkdir()
    data = (src / "cut_0.mcap").read_bytes()[:size]
    (dst / "cut_0.mcap").write_bytes(data)
    return dst


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(fraction=st.floats(0.0, 1.0))
def test_a_cut_anywhere_keeps_every_message_flushed_before_it(flushed_bag, tmp_path, fraction):
    bag, sent, flushed_at = flushed_bag
    size = int(fraction * flushed_at[-1])
    copy = cut_copy(bag, Path(tempfile.mkdtemp(dir=tmp_path)) / "cut", size)
    recover(copy)
    got = [(m.log_time_ns, m.data) for m in read_messages(copy)]
    guaranteed = sum(PER_BATCH for end in flushed_at if end <= size)
    assert got == sent[: len(got)]  # a prefix, nothing reordered or invented
    assert len(got) >= guaranteed
    assert read_metadata(copy).message_count == len(got)
    shutil.rmtree(copy.parent)


def test_recovered_bag_is_read_by_rosbags_with_regenerated_metadata(flushed_bag, tmp_path):
    bag, sent, flushed_at = flushed_bag
    copy = cut_copy(bag, tmp_path / "cut", flushed_at[3] + 100)  # in the 5th batch's chunk
    report = recover(copy)
    assert report.rewritten == [str(copy / "cut_0.mcap")]
    assert report.files[0].messages == 4 * PER_BATCH and report.files[0].stopped_at
    assert [t for _, t, _ in rosbags_messages(copy)] == [t for t, _ in sent[: 4 * PER_BATCH]]
    meta = read_metadata(copy)
    (topic,) = meta.topics
    assert (topic.name, topic.message_count) == ("/snake/joint_states", 4 * PER_BATCH)
    assert meta.files[0].starting_time_ns == sent[0][0]


def test_a_corrupted_chunk_ends_the_readable_part(flushed_bag, tmp_path):
    bag, sent, flushed_at = flushed_bag
    copy = cut_copy(bag, tmp_path / "cut", flushed_at[-1])
    path = copy / "cut_0.mcap"
    data = bytearray(path.read_bytes())
    data[flushed_at[1] + 200] ^= 0xFF  # inside the third chunk: its CRC no longer matches
    path.write_bytes(bytes(data))
    recover(copy)
    assert [(m.log_time_ns, m.data) for m in read_messages(copy)] == sent[: 2 * PER_BATCH]


def test_complete_files_are_left_as_they_are(tmp_path):
    bag = tmp_path / "whole"
    writer = new_writer(bag, max_bag_size=4096, chunk_size=1024)
    sent = write_series(writer, 120)
    writer.close()
    before = {p.name: p.read_bytes() for p in bag.glob("*.mcap")}
    (bag / "metadata.yaml").unlink()
    report = recover(bag)
    assert report.rewritten == []
    assert {p.name: p.read_bytes() for p in bag.glob("*.mcap")} == before
    assert [(m.log_time_ns, m.data) for m in read_messages(bag)] == sent


def test_a_split_bag_killed_in_its_third_file(tmp_path):
    bag = tmp_path / "multi"
    writer = new_writer(bag, chunk_size=2048)
    sent = write_series(writer, 30)
    writer.split()
    sent += write_series(writer, 30, t0=2 * 10**9)
    writer.split()
    sent += write_series(writer, 30, t0=3 * 10**9)
    writer.flush()
    last = (bag / "multi_2.mcap").read_bytes()
    unflushed = write_series(writer, 5, t0=4 * 10**9)
    writer.close()
    (bag / "multi_2.mcap").write_bytes(last)  # as SIGKILL leaves it
    # metadata.yaml as written at the last split: it does not know multi_2.mcap yet.
    meta = read_metadata(bag)
    meta.files = meta.files[:2]
    write_metadata(bag, meta)
    with pytest.raises(BagReadError, match=r"multi_2\.mcap .*recover"):
        list(read_messages(bag))
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9")  # torn
    report = recover(bag)
    assert report.rewritten == [str(bag / "multi_2.mcap")]
    got = [(m.log_time_ns, m.data) for m in read_messages(bag)]
    assert got == sent and unflushed[0] not in got
    assert [f.message_count for f in read_metadata(bag).files] == [30, 30, 30]
    assert len(rosbags_messages(bag)) == 90


def test_scan_reports_where_a_file_ends(tmp_path):
    (tmp_path / "empty.mcap").write_bytes(b"")
    scan = scan_file(tmp_path / "empty.mcap")
    assert not scan.complete and scan.error and scan.messages == []


def test_recover_refuses_what_is_not_a_bag(tmp_path):
    with pytest.raises(BagReadError, match="no bag directory"):
        recover(tmp_path / "absent")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagReadError, match=r"no \.mcap files"):
        recover(tmp_path / "empty")


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["snake-bag", *args], capture_output=True, text=True, timeout=60)


def test_cli_recover_info_and_check(flushed_bag, tmp_path):
    bag, _sent, flushed_at = flushed_bag
    copy = cut_copy(bag, tmp_path / "cli", flushed_at[2] + 10)
    info = run_cli("info", str(copy))
    assert info.returncode == 1 and "snake-bag recover" in info.stderr
    assert len(info.stderr.strip().splitlines()) == 1
    check = run_cli("check", str(copy))
    assert check.returncode == 1 and "recover" in check.stderr
    fixed = run_cli("recover", str(copy))
    assert fixed.returncode == 0, fixed.stderr
    assert f"recovered {3 * PER_BATCH} messages" in fixed.stdout
    info = run_cli("info", str(copy))
    assert info.returncode == 0
    assert f"/snake/joint_states  [sensor_msgs/msg/JointState]  {3 * PER_BATCH} msgs" in info.stdout
    assert (
        run_cli("check", str(copy)).stdout.strip()
        == f"1 file(s), {3 * PER_BATCH} messages readable"
    )
    missing = run_cli("recover", str(tmp_path / "nothing"))
    assert missing.returncode == 1 and "no bag directory" in missing.stderr


def test_joint_state_helper_is_exact_cdr():
    # rosbags' serializer gives the 4-byte encapsulation header and no trailing padding.
    data = joint_state(1)
    assert data[:4] == b"\x00\x01\x00\x00"
