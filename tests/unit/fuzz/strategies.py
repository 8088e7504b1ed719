"""Hypothesis strategies shared by the fuzz tests."""

from hypothesis import strategies as st

#: any YAML-like value: None, bools, ints, floats (NaN included), short text, and lists and
#: mappings of them
anything = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True)
    | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=10), inner,
                                                                 max_size=4),
    max_leaves=12)
