"""The Hilbert order of load cases (statics/pathorder.py): a permutation, and on a full grid
a path whose every step goes to a neighbouring cell, in any dimension."""
import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from modten_design.statics.pathorder import hilbert_order


@pytest.mark.parametrize("d, bits", [(2, 1), (2, 4), (3, 2), (4, 2), (5, 1)])
def test_on_a_full_grid_every_step_goes_to_a_neighbouring_cell(d, bits):
    n = 1 << bits
    grid = np.array(list(itertools.product(range(n), repeat=d)), float)
    order = hilbert_order(grid[::-1], bits=bits)        # any input order
    assert sorted(order) == list(range(len(grid)))
    steps = np.abs(np.diff(grid[::-1][order], axis=0)).sum(axis=1)
    np.testing.assert_array_equal(steps, 1.0)


def test_random_cases_follow_a_short_path():
    # 1,000 cases uniform in a square: consecutive ones about 1/sqrt(B) apart, not 0.5
    X = np.random.default_rng(3).uniform(0, 4, (1000, 2))
    step = np.linalg.norm(np.diff(X[hilbert_order(X)], axis=0), axis=1)
    assert step.mean() < 0.05 * 4 and step.max() < 0.2 * 4
    assert np.linalg.norm(np.diff(X, axis=0), axis=1).mean() > 0.4 * 4


@settings(max_examples=60, deadline=None)
@given(arrays(float, st.tuples(st.integers(0, 40), st.integers(0, 6)),
              elements=st.floats(-1e6, 1e6)))
def test_is_a_permutation_for_any_cases(X):
    order = hilbert_order(X)
    assert sorted(order.tolist()) == list(range(len(X)))


def test_equal_cases_keep_their_order_and_bad_shapes_are_refused():
    X = np.zeros((5, 2))
    np.testing.assert_array_equal(hilbert_order(X), np.arange(5))
    np.testing.assert_array_equal(hilbert_order(np.array([[3.0], [1.0], [2.0]])), [1, 2, 0])
    with pytest.raises(ValueError, match="cases, d"):
        hilbert_order(np.zeros(4))
