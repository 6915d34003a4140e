"""Percentages for people: 100 % and 0 % only when exact (a cell that lost one scenario of 1024
must not read as converging in all of them, in a picture, a warning, a report or a table)."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from wmr_fast._format import percent


def test_exact_ends_and_ordinary_values() -> None:
    assert percent(1.0) == "100%" and percent(0.0) == "0%"
    assert percent(0.5) == "50%" and percent(0.123456, 1) == "12.3%"
    assert percent(1023 / 1024) == "99.9%" and percent(1 / 1024) == "0.1%"
    assert percent(0.9995) == "99.95%" and percent(0.99999) == "99.999%"
    assert percent(0.997, 1, 8) == "    99.7%" and percent(1.0, 1, 8) == "   100.0%"
    assert percent(1e-9) == "0.0000001%"
    assert percent(math.nan) == "nan%"


@given(
    st.integers(min_value=1, max_value=10**6).flatmap(
        lambda n: st.tuples(st.just(n), st.integers(min_value=0, max_value=n))
    ),
    st.integers(min_value=0, max_value=2),
)
def test_a_share_of_scenarios_never_rounds_to_all_or_none(
    share: tuple[int, int], decimals: int
) -> None:
    n, k = share
    text = percent(k / n, decimals)
    value = float(text.rstrip("%"))
    assert (value == 100.0) == (k == n) and (value == 0.0) == (k == 0), (k, n, text)
    assert abs(value - 100 * k / n) <= 0.5 * 10.0**-decimals + 1e-9
