"""``min_dwell`` per direction (docs/method.md §5): a take-over never waits for a hand-back's dwell.

The offline leader rule (``decide_leader``) and the online one (``leader_update``) are checked
against a plain per-step reference written here.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from robconf.exceptions import SpecError
from robconf.role_change.kernels import HUMAN, ROBOT, LeaderState, decide_leader, leader_update
from robconf.role_change.params import RoleParams, RolesSection, role_params
from robconf.scoring.spec import read_spec


def _reference(time, omega, h, takeover, handback):
    leader, last, out = HUMAN, None, []
    for t, w in zip(time, omega, strict=True):
        if w == w:  # no decision where Ω is NaN
            wants = w < -h if leader == HUMAN else w > h
            dwell = takeover if leader == HUMAN else handback
            if wants and (last is None or t - last >= dwell - 1e-9 * max(1.0, abs(t))):
                leader, last = ROBOT - leader, t
        out.append(leader)
    return np.array(out, dtype=np.int8)


@settings(max_examples=150, deadline=None)
@given(omega=st.lists(st.one_of(st.floats(-5, 5), st.just(float("nan"))), min_size=1, max_size=80),
       takeover=st.sampled_from([0.0, 0.3, 1.0]), handback=st.sampled_from([0.0, 0.5, 2.0, 3.0]),
       h=st.sampled_from([0.0, 1.0]))
def test_offline_and_online_equal_the_plain_reference(omega, takeover, handback, h):
    time = np.arange(len(omega)) * 0.1
    params = RoleParams(hysteresis=h, min_dwell_takeover=takeover, min_dwell_handback=handback)
    ref = _reference(time, np.asarray(omega), h, takeover, handback)
    off, _ = decide_leader(time, np.asarray(omega), params)
    np.testing.assert_array_equal(off, ref)
    state, online = LeaderState(), []
    for t, w in zip(time, omega, strict=True):
        state, _ = leader_update(state, float(w), float(t), params)
        online.append(state.leader)
    np.testing.assert_array_equal(online, ref)


def test_takeover_does_not_wait_for_the_handback_dwell():
    time = np.arange(60) * 0.1
    omega = np.full(60, 1.0)
    omega[5], omega[10], omega[20] = -1.0, 1.0, -1.0  # take over at 0.5, back at 1.0, over again at 2.0
    omega[11:20] = -1.0
    symmetric = RoleParams(min_dwell=3.0)
    per = role_params(RolesSection.model_validate({"min_dwell": {"takeover": 0.0, "handback": 3.0}}), 0.1)
    leader_s, _ = decide_leader(time, omega, symmetric)
    leader_p, _ = decide_leader(time, omega, per)
    assert np.flatnonzero(np.diff(leader_p.astype(int)) != 0).tolist() == \
        np.flatnonzero(np.diff(_reference(time, omega, 0.0, 0.0, 3.0).astype(int)) != 0).tolist()
    assert leader_p[5] == ROBOT and leader_s[5] == ROBOT
    # the hand-back waits 3 s in both; the per-direction take-over after it does not wait
    assert leader_p[10] == ROBOT
    first_back = int(np.flatnonzero(leader_p[6:] == HUMAN)[0]) + 6
    assert time[first_back] == pytest.approx(3.5)


def test_spec_form_and_errors():
    text = ("task: t\nt_step: 0.1\ntau: 0.1\nobservations: {a: {signal: s/x}}\n"
            "components: {c: {penalties: [{observe: a, shape: constant}]}}\nroles: {min_dwell: %s}\n")
    spec = read_spec(text % "{takeover: 0.5, handback: 3}")
    p = role_params(spec.roles, spec.t_step)
    assert (p.dwell_before(True), p.dwell_before(False)) == (0.5, 3.0)
    assert role_params(spec.roles, spec.t_step, min_dwell=1.0).dwell_before(True) == 1.0  # --min-dwell: both
    assert role_params(read_spec(text % "2").roles, 0.1).dwell_before(True) == 2.0
    with pytest.raises(SpecError, match="roles.min_dwell"):
        read_spec(text % "{takeover: -1}")
    with pytest.raises(SpecError, match="roles.min_dwell"):
        read_spec(text % "{takeover: 1, later: 2}")
