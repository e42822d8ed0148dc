"""metadata.yaml: what is written reads back, and a file that is not a bag's metadata
is refused with BagReadError (whichever YAML parser PyYAML was built with)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from snake_record.errors import BagReadError
from snake_record.metadata import (
    METADATA_FILE,
    BagMetadata,
    FileInfo,
    TopicInfo,
    read_metadata,
    write_metadata,
)

# custom_data holds JSON the experiments write (parameters, conditions): any text
TEXT = st.text(st.characters(blacklist_categories=("Cs",)), max_size=200)


@settings(max_examples=60, deadline=None)
@given(
    custom=st.dictionaries(TEXT.filter(bool), TEXT, max_size=4),
    count=st.integers(0, 2**40),
    name=st.from_regex(r"/[a-z][a-z0-9_]{0,20}(/[a-z][a-z0-9_]{0,20}){0,2}", fullmatch=True),
)
def test_written_metadata_reads_back(tmp_path_factory, custom, count, name):
    bag = tmp_path_factory.mktemp("bag")
    meta = BagMetadata(
        topics=[TopicInfo(name, "std_msgs/msg/Header", message_count=count)],
        files=[FileInfo("bag_0.mcap", 10, 20, count)],
        custom_data=custom,
    )
    write_metadata(bag, meta)
    back = read_metadata(bag)
    assert back.custom_data == custom
    assert [(t.name, t.type, t.message_count) for t in back.topics] == [
        (name, "std_msgs/msg/Header", count)
    ]
    assert back.message_count == count


@pytest.mark.parametrize(
    "text, reason",
    [
        ("rosbag2_bagfile_information: [unclosed\n", "is not YAML"),
        ("- just\n- a list\n", "has no rosbag2_bagfile_information"),
        ("rosbag2_bagfile_information:\n  version: nine\n", "invalid bag metadata"),
    ],
)
def test_a_file_that_is_not_bag_metadata_is_refused(tmp_path, text, reason):
    (tmp_path / METADATA_FILE).write_text(text, encoding="utf-8")
    with pytest.raises(BagReadError, match=reason):
        read_metadata(tmp_path)


def test_a_missing_file_says_which(tmp_path):
    with pytest.raises(BagReadError, match=f"cannot read .*{METADATA_FILE}"):
        read_metadata(tmp_path)
