"""The Fast DDS profile of the stack's processes (config/fastdds_profiles.xml).

One setting, a writer's max_blocking_time of 1 s: the time rmw_fastrtps waits,
before answering a service request or an action goal, for the server to have
matched the client's response reader (ros2/rmw_fastrtps#842; the file says
more). It is applied through Fast DDS's FASTRTPS_DEFAULT_PROFILES_FILE, read
when the process creates its first participant, so `apply` runs before
rclpy.init. A profile file of the user's own (that variable or Fast DDS 3's
FASTDDS_DEFAULT_PROFILES_FILE) is left alone, and so is another RMW.
"""

from __future__ import annotations

import os
from collections.abc import Callable, MutableMapping
from pathlib import Path

VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"  # Fast DDS 2.x (Jazzy's rmw_fastrtps)
OWN = (VARIABLE, "FASTDDS_DEFAULT_PROFILES_FILE")
FAST_DDS = ("", "rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")  # "": the default RMW
FILE = "fastdds_profiles.xml"


def _installed() -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("snake_common")) / "config" / FILE


def apply(
    environ: MutableMapping[str, str] = os.environ,
    profile: Callable[[], Path] = _installed,
) -> str | None:
    """Point Fast DDS at the stack's profile unless the user has one or another RMW
    runs; return the path set, or None when nothing was changed."""
    if any(environ.get(name) for name in OWN):
        return None
    if environ.get("RMW_IMPLEMENTATION", "") not in FAST_DDS:
        return None
    try:
        path = profile()
    except (ImportError, LookupError):  # no ament index, or not installed in it
        return None
    if not path.is_file():
        return None
    environ[VARIABLE] = str(path)
    return str(path)
