"""The ``age`` op's deadband (docs/method.md §4.1) equals a plain per-sample loop exactly.

:func:`robconf.scoring.kernels.change_times` decides most samples without walking them (a step
of more than 2·tol from the previous sample is a change whatever the reference); the oracle is
the sequential definition: a sample changes the signal when an element differs by more than
``tol`` from the value at the last change (NaN equals NaN, NaN against a number is a change).
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from robconf.scoring.kernels import ChangeState, change_times


def per_sample(t, v, tol, state=None):
    flat = np.asarray(v, dtype=np.float64).reshape(len(t), -1)
    ref, t_ref = (flat[0], t[0]) if state is None else (state.ref, state.time)
    out = []
    for ti, row in zip(t, flat):
        moved = False
        for a, b in zip(row, ref):
            if (a != a) != (b != b) or abs(a - b) > tol:
                moved = True
        if moved:
            ref, t_ref = row, ti
        out.append(t_ref)
    return np.array(out), np.asarray(ref, dtype=np.float64)


values = st.sampled_from([0.0, 0.001, -0.001, 0.004, 0.01, 0.5, -2.0, np.nan, np.inf])


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 3).flatmap(lambda d: st.tuples(
    st.just(d), st.lists(st.lists(values, min_size=d, max_size=d), min_size=1, max_size=120))),
    st.sampled_from([0.001, 0.003, 0.02, 1.0]), st.booleans(), st.sampled_from(["walk", "raw", "frozen"]))
def test_change_times_equals_the_per_sample_deadband(case, tol, carried, kind):
    d, rows = case
    v = np.array(rows, dtype=np.float64)
    if kind == "walk":
        with np.errstate(invalid="ignore"):
            v = np.cumsum(v, axis=0)
    elif kind == "frozen":
        v[len(v) // 4:] = v[len(v) // 4]
    t = np.arange(len(v)) * 0.01
    state = ChangeState(np.full(d, 0.002), -1.0) if carried else None
    times, end = change_times(t, v, tol, state)
    want, ref = per_sample(t, v, tol, state)
    np.testing.assert_array_equal(times, want)
    np.testing.assert_array_equal(end.ref, ref)


def test_long_quiet_stretch_then_a_small_change_is_found():
    """The block search through a frozen stretch stops at the first sample past tol."""
    v = np.zeros(10_000)
    v[7_777:] = 0.011  # and it stays there
    times, _ = change_times(np.arange(10_000.0), v, 0.01)
    assert times[7_776] == 0.0 and times[7_777] == 7_777.0 and times[-1] == 7_777.0
