"""Hypothesis strategies for well-formed and malformed inputs of every input path."""

import math

from hypothesis import strategies as st

HUGE = [1e308, -1e308, 1e300, 1e-320, 10**30, -(10**30), 2**63 - 1]
BEYOND_FLOAT = [10**400, -(10**400)]


def junk_scalars(beyond_float: bool = True) -> st.SearchStrategy:
    """Any value a user, a TOML file or a widget may hand us: numbers of every size and sign,
    NaN/inf, integers beyond float range (``beyond_float``), strings (numeric and not),
    booleans, None. Without ``beyond_float`` finite magnitudes stay below 1e100."""
    big = 10**400 if beyond_float else 10**100
    floats = (st.floats(allow_nan=True, allow_infinity=True) if beyond_float else
              st.one_of(st.floats(-1e100, 1e100).filter(lambda x: x == 0 or abs(x) > 1e-100),
                        st.sampled_from([math.nan, math.inf])))
    return st.one_of(
        floats,
        st.integers(min_value=-big, max_value=big),
        st.sampled_from((HUGE + BEYOND_FLOAT if beyond_float else [1e99, -1e99, 1e-99])
                        + [math.nan, math.inf, -math.inf, 0, 0.0, -0.0, 1, -1]),
        st.text(max_size=8),
        st.sampled_from(["1", "1e3", "nan", "inf", "", " ", "0x10", "1,5"]),
        st.booleans(),
        st.none(),
    )


junk_scalar = junk_scalars()
junk_value = st.one_of(junk_scalar, st.lists(junk_scalar, max_size=3),
                       st.dictionaries(st.text(max_size=4), junk_scalar, max_size=2))


def plausible(lo: float, hi: float, junk: st.SearchStrategy = junk_scalar) -> st.SearchStrategy:
    """Mostly valid numbers in [lo, hi], sometimes junk: keeps deep validation paths reached."""
    return st.one_of(st.floats(min_value=lo, max_value=hi), st.floats(min_value=lo, max_value=hi),
                     junk)


LAYER_KEYS = {"thickness": (0.1, 100.0), "E": (1e5, 1e10), "nu": (0.0, 0.499),
              "cs": (20.0, 2000.0), "cp": (40.0, 5000.0), "rho": (1000.0, 2500.0),
              "eta": (0.0, 0.2)}


@st.composite
def layer_row(draw: st.DrawFn) -> dict:
    """One [[site.layers]] table: a random subset of the keys, plausible or junk values, and
    sometimes an unknown key."""
    keys = draw(st.sets(st.sampled_from(sorted(LAYER_KEYS)), max_size=len(LAYER_KEYS)))
    row = {k: draw(plausible(*LAYER_KEYS[k])) for k in keys}
    if draw(st.booleans().map(lambda b: b and draw(st.integers(0, 9)) == 0)):
        row[draw(st.text(min_size=1, max_size=6))] = draw(junk_value)
    return row


layer_table = st.one_of(st.lists(layer_row(), min_size=0, max_size=5), junk_value)


@st.composite
def valid_profile_rows(draw: st.DrawFn, max_layers: int = 3) -> list[tuple]:
    """(thickness m | None, c_S m/s, ν, η) rows of a valid profile: ν up to 0.499, layers
    0.1–100 m, c_S 20–2000 m/s, η 0–0.2 (issue 14)."""
    n = draw(st.integers(1, max_layers))
    rows = []
    for i in range(n):
        h = None if i == n - 1 else draw(st.floats(0.1, 100.0))
        rows.append((h, draw(st.floats(20.0, 2000.0)), draw(st.floats(0.0, 0.499)),
                     draw(st.floats(0.0, 0.2))))
    return rows
