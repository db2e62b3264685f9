# SPDX-License-Identifier: GPL-3.0-or-later
"""Any change to a valid block gives a result with finite numbers, or one ResectionError."""

import copy
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core import ResectionError, adjust_json
from synth import block_scenes

BASE = block_scenes.building(np.random.default_rng(31), n_photos=4, n_ties=30).to_json(
    np.random.default_rng(32), noise_px=0.5
)

LEAVES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.lists(st.floats(-1e4, 1e4), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


PATHS = [p for p in _paths(BASE) if p]


def _finite(x):
    if isinstance(x, float):
        return math.isfinite(x)
    if isinstance(x, dict):
        return all(_finite(v) for v in x.values())
    if isinstance(x, list):
        return all(_finite(v) for v in x)
    return True


@settings(max_examples=120, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(PATHS), LEAVES, st.booleans()), min_size=1, max_size=3))
def test_a_changed_block_gives_finite_numbers_or_one_clear_error(changes):
    data = copy.deepcopy(BASE)
    for path, value, delete in changes:
        target = data
        try:
            for key in path[:-1]:
                target = target[key]
            if delete:
                del target[path[-1]]
            else:
                target[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    try:
        out = adjust_json(data)
    except ResectionError as exc:
        assert str(exc).strip()
        return
    assert _finite(out)
