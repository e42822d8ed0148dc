"""The harness every integration test uses: real node processes over real DDS.

- claim_domain_id(): a ROS_DOMAIN_ID no other test session on this machine holds
  (an flock'ed file per id, released when the process exits).
- Graph, NodeProcess, wait_until, HarnessError: snake_common.graph, which the
  benchmarks use too.
"""

from __future__ import annotations

from snake_common.domains import claim_domain_id, release_domain_id
from snake_common.graph import Graph, HarnessError, NodeProcess, wait_until
from snake_common.node_args import format_param, ros_arguments

__all__ = [
    "Graph",
    "HarnessError",
    "NodeProcess",
    "claim_domain_id",
    "format_param",
    "release_domain_id",
    "ros_arguments",
    "wait_until",
]
