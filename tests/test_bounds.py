"""core/bounds.py: what a node's reported result may be before it reaches a results row."""

import json
import math

from hypothesis import given
from hypothesis import strategies as st

from tartarus_py.core.bounds import MAX_DEPTH, json_problem

scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(2**53), 2**53)
    | st.floats(allow_nan=False, allow_infinity=False, min_value=-1e15, max_value=1e15)
    | st.text(max_size=20)
)
values = st.recursive(
    scalars,
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4)
    ),
    max_leaves=40,
)


def _depth(v):
    if isinstance(v, dict):
        return 1 + max(map(_depth, v.values()), default=0)
    if isinstance(v, list):
        return 1 + max(map(_depth, v), default=0)
    return 0


@given(values)
def test_bounded_json_passes_and_writes_as_valid_json(v):
    problem = json_problem(v)
    assert (problem is None) == (_depth(v) <= MAX_DEPTH)
    if problem is None:
        assert json.loads(json.dumps(v, allow_nan=False)) == v


@given(values, st.sampled_from([math.nan, math.inf, -math.inf, 2.0**60, 2**60, b"x", (1,)]))
def test_one_bad_value_anywhere_is_found_with_its_path(v, bad):
    doc = {"a": [v, {"b": bad}]}
    if isinstance(bad, tuple):  # tuples are lists to msgspec: a bad one must hold a bad value
        doc = {"a": [v, {"b": (math.nan,)}]}
    problem = json_problem(doc)
    assert problem is not None and "$.a[1].b" in problem


def test_nesting_thousands_deep_is_refused_without_recursing():
    deep: object = 1
    for _ in range(100_000):
        deep = [deep]
    assert "nested deeper than" in json_problem({"result": deep})
    assert json_problem({1: 2}) is not None  # keys are strings
    assert json_problem("x" * 20_000) is not None
    assert json_problem(list(range(10)), items=5) == "more than 5 values"
