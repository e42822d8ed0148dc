"""The simulator's exception types (one root, so callers can catch the family)."""


class SimError(Exception):
    """Root of every error the simulator core raises."""


class ConfigError(SimError, ValueError):
    """A configuration value the model cannot run with."""


class CommandError(SimError, ValueError):
    """A joint command that was refused; the last valid setpoint stays.

    kind is a short machine-readable reason (counted in diagnostics).
    """

    def __init__(self, kind: str, message: str):
        super().__init__(message)
        self.kind = kind
