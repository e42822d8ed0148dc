"""The two places the stack reaches into rclpy's private API, each with a fallback.

rclpy 7 (Jazzy) exposes neither of these publicly; both are guarded so that a
different rclpy build degrades to the fallback instead of failing at import.

- RCLError: the exception rclpy's C extension raises (e.g. when Ctrl-C lands
  inside node construction, or a publish after the context shut down); it is
  defined only in rclpy._rclpy_pybind11. Fallback: RuntimeError, its base.
- lifecycle_state(): a lifecycle node's own state label. rclpy keeps it in
  LifecycleNode._state_machine (its get_state service reads the same); there is
  no public getter. Fallback: None, and the caller uses what it knows itself.
"""

from __future__ import annotations

from typing import Any

try:
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover - other rclpy builds
    RCLError = RuntimeError


def lifecycle_state(node: Any) -> str | None:
    """The lifecycle state label ('unconfigured', 'inactive', ...), or None if unknown."""
    machine = getattr(node, "_state_machine", None)
    try:
        return str(machine.current_state[1])
    except (AttributeError, IndexError, TypeError):
        return None
