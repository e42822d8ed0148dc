"""The parameters a recording was made with, and the defaults assumed where it does not say.

An experiment stores its resolved parameters with each bag (conversions.py);
a foreign bag, or one whose stored parameters cannot be read, has none. The
analyses then take the shared table's default (snake_common.params), and each
value so assumed is kept on the recording, so that the summary warns naming it
(docs/results.md): a result computed for the default robot is not silently
that of the robot that was recorded.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from snake_common.params import BY_NAME

from snake_analysis.recording import Recording
from snake_analysis.run_warnings import WarningKind


def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def parameter(rec: Recording, name: str) -> Any:
    """rec's value of the table parameter `name`, or its default, noted in rec.assumed.

    A stored value outside the table's range or choices is a ParameterError (a
    ValueError naming the parameter): it was not a run this stack could make.
    """
    spec = BY_NAME[name]
    value = rec.parameters.get(name)
    if _missing(value):
        rec.assumed[name] = spec.default
        return spec.default
    return spec.coerce(value)


def _why(rec: Recording) -> str:
    if rec.parameters_error:
        return f"its stored parameters could not be read ({rec.parameters_error})"
    if not rec.parameters:
        return "it stores no parameters"
    return "it does not store them"


def assumed_warnings(recordings: Sequence[Recording]) -> list[dict]:
    """One warning per recording that had defaults assumed, naming each value and its unit."""
    found = []
    for rec in recordings:
        if not rec.assumed:
            continue
        values = ", ".join(
            f"{name} = {value}{' ' + BY_NAME[name].unit if BY_NAME[name].unit else ''}"
            for name, value in sorted(rec.assumed.items())
        )
        found.append(
            {
                "kind": WarningKind.ASSUMED_PARAMETERS,
                "bag": rec.name,
                "parameters": dict(sorted(rec.assumed.items())),
                "message": f"the table's defaults were assumed, as {_why(rec)}: {values}",
            }
        )
    return found
