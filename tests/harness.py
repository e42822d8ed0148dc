"""The harness every integration test uses: real node processes over real DDS.

- claim_domain_id(): a ROS_DOMAIN_ID no other test session on this machine holds
  (an flock'ed file per id, released when the process exits).
- Graph: snake_common.graph; NodeProcess, wait_until, ProcessError:
  snake_common.processes (the experiment runner's too). The benchmarks use them
  as well.
"""

from __future__ import annotations

from snake_common.domains import claim_domain_id, release_domain_id
from snake_common.graph import Graph
from snake_common.node_args import format_param, ros_arguments
from snake_common.processes import NodeProcess, ProcessError, wait_until

__all__ = [
    "Graph",
    "NodeProcess",
    "ProcessError",
    "claim_domain_id",
    "format_param",
    "release_domain_id",
    "ros_arguments",
    "wait_until",
]
