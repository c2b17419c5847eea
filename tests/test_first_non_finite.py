"""``report.blocks.first_non_finite``: the key path of the first NaN or infinity in a nested
record, formed only for the bad value. Asserted against the path-per-number recursion it
replaced (kept here as the oracle) on random records and on the edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isph_verify.report.blocks import first_non_finite


def _oracle(obj, path: str = ""):
    if isinstance(obj, dict):
        for k, v in obj.items():
            bad = _oracle(v, f"{path}.{k}" if path else str(k))
            if bad is not None:
                return bad
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            bad = _oracle(v, f"{path}[{i}]")
            if bad is not None:
                return bad
    elif isinstance(obj, float) and not math.isfinite(obj):
        return path or "(value)"
    elif hasattr(obj, "dtype") and getattr(obj.dtype, "kind", "") in "fc":
        arr = np.asarray(obj)
        if not np.isfinite(arr).all():
            idx = np.argwhere(~np.isfinite(arr))[0]
            return path + "".join(f"[{int(i)}]" for i in idx)
    return None


def _record(rng, depth=0):
    """A random record: dicts, lists, tuples, floats (rarely NaN or inf), ints, bools,
    strings, None, numpy scalars and arrays (rarely with a NaN)."""
    r = rng.random()
    if depth < 4 and r < 0.3:
        return {f"k{i}": _record(rng, depth + 1) for i in range(rng.integers(0, 5))}
    if depth < 4 and r < 0.5:
        seq = [_record(rng, depth + 1) for _ in range(rng.integers(0, 6))]
        return seq if rng.random() < 0.8 else tuple(seq)
    if r < 0.55:
        a = rng.random((2, 3))
        if rng.random() < 0.2:
            a[rng.integers(2), rng.integers(3)] = np.nan
        return a
    leaves = [
        1.5,
        float("nan"),
        float("-inf"),
        3,
        True,
        "text",
        None,
        np.float64(2.0),
        np.float64("inf"),
        np.int64(4),
        np.bool_(True),
    ]
    weights = np.array([40, 1, 1, 5, 3, 3, 3, 3, 1, 2, 2], float)
    return leaves[rng.choice(len(leaves), p=weights / weights.sum())]


def test_matches_the_path_per_number_recursion_on_random_records():
    """1000 random records (about a quarter hold a non-finite value): the same path or None
    each time (the oracle is the previous implementation)."""
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(1000):
        rec = _record(rng)
        expected = _oracle(rec)
        assert first_non_finite(rec) == expected
        assert first_non_finite(rec, "top") == _oracle(rec, "top")
        found += expected is not None
    assert 100 < found < 900


@pytest.mark.parametrize(
    "obj, path",
    [
        (float("nan"), "(value)"),
        ({"": float("nan")}, "(value)"),
        ({"a": [1.0, {"b": (2.0, float("inf"))}]}, "a[1].b[1]"),
        ({"a": np.array([[1.0, 2.0], [np.nan, 1.0]])}, "a[1][0]"),
        (np.array(np.nan), ""),
        ({"a": [True, "x", None, 3, np.float64("nan")]}, "a[4]"),
        ({"a": [1.0, 2.0], "b": {"c": 4}}, None),
    ],
)
def test_edge_cases(obj, path):
    assert first_non_finite(obj) == path == _oracle(obj)
