"""lengths.displacement_text: mm below a metre, m (marked) from a metre on."""

import pytest
from hypothesis import given
from hypothesis import strategies as st
from snake_analysis.lengths import displacement_text


@given(st.floats(-1e4, 1e4, allow_nan=False), st.integers(0, 3))
def test_the_text_reads_back_as_the_length(value, decimals):
    text = displacement_text(value, decimals)
    if abs(value) >= 1.0:
        assert text.endswith(" m")
        assert float(text[:-2]) == pytest.approx(value, abs=0.51 * 10**-decimals)
    else:
        assert float(text) == pytest.approx(1e3 * value, abs=0.51 * 10**-decimals)


def test_a_slide_of_hundreds_of_metres_and_a_slip_of_millimetres():
    assert displacement_text(248.3363) == "248.3 m"
    assert displacement_text(0.0516) == "51.6"
    assert displacement_text(0.0001, 2) == "0.10"
