"""How a length is written for a reader: the report's matrix and the stability figure."""

from __future__ import annotations


def displacement_text(value_m: float, decimals: int = 1) -> str:
    """In mm, or in m with its unit from a metre on: a lost anchor slides hundreds of
    metres in the endless simulated pipe (docs/sim.md "Pipes"), which read as
    "248336.3" in a column of mm."""
    if abs(value_m) >= 1.0:
        return f"{value_m:.{decimals}f} m"
    return f"{1e3 * value_m:.{decimals}f}"
