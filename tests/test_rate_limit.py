"""The rated-limit filter (``sim/rate_limit.py``): a reference within the ratings is sent bit for bit; one over
them is sent within them (as the judge measures: 1 ms differences) and rejoined; a dynamic problem whose re-plan
asked for 2.7 × the rated acceleration is sent within it."""

from __future__ import annotations

import numpy as np
import pytest
from test_moving_world import dynamic_record

from fabricctl.robots.description import RatedLimits
from fabricctl.sim.judge import Judge
from fabricctl.sim.rate_limit import RateLimiter

V, A, J = np.array([2.0, 2.0]), np.array([10.0, 7.5]), np.array([5000.0, 3750.0])
T = np.arange(2000) * 1e-3


def _reference(acc: np.ndarray):
    """Positions and velocities integrating ``acc`` (rows at ``T``) exactly for piecewise-constant steps."""
    v = np.concatenate([[np.zeros(2)], np.cumsum(acc[1:] * 1e-3, axis=0)])
    q = np.concatenate([[np.zeros(2)], np.cumsum(v[:-1] * 1e-3 + 0.5 * acc[1:] * 1e-6, axis=0)])
    return q, v, acc


def _send(acc: np.ndarray, block: int = 5):
    limiter = RateLimiter(V, A, J)
    ref = _reference(acc)
    sent = tuple(r.copy() for r in ref)
    for k in range(0, len(T), block):
        limiter(T[k : k + block], *(s[k : k + block] for s in sent))
    return ref, sent, limiter


def _judge(acc: np.ndarray):
    rated = RatedLimits(velocity=V, acceleration=A, effort=np.ones(2), jerk=J)
    return Judge(rated, None, None, clip_steps=1).reference(T, acc)[1:]


def test_a_reference_within_the_ratings_is_sent_bit_for_bit():
    acc = np.stack([6.0 * np.sin(2 * np.pi * T), -5.0 * np.sin(3 * np.pi * T)], axis=1)
    ref, sent, limiter = _send(acc)
    assert limiter.limited == 0
    assert all(np.array_equal(r, s) for r, s in zip(ref, sent, strict=True))


def test_a_reference_over_the_ratings_is_sent_within_them_and_rejoined():
    acc = np.zeros((len(T), 2))
    acc[500:550] = [30.0, -20.0]  # 3 × and 2.7 × the rated accelerations for 50 ms, switched in one sample
    ref, sent, limiter = _send(acc)
    assert _judge(ref[2]) != (None, None)  # the reference breaks both ratings
    assert _judge(sent[2]) == (None, None)  # what is sent keeps them
    assert np.all(np.abs(sent[1]) <= V)
    changed = np.flatnonzero(np.any(sent[0] != ref[0], axis=1))
    assert changed[0] == 500 and limiter.limited == changed.size
    assert changed[-1] < 1500  # rejoined, critically damped at ω = 20 /s, and sent bit for bit after
    assert all(np.array_equal(r[1500:], s[1500:]) for r, s in zip(ref, sent, strict=True))
    q, v, a = sent  # the command is a motion: its positions integrate its velocities and accelerations
    assert np.allclose(np.diff(q, axis=0)[500:1000], (v[:-1] * 1e-3 + 0.5 * a[1:] * 1e-6)[500:1000], atol=1e-12)


def test_the_command_is_sampled_forward_in_time():
    limiter = RateLimiter(V, A, J)
    row = np.zeros((1, 2))
    limiter(np.array([0.01]), row.copy(), row.copy(), row.copy())
    with pytest.raises(ValueError, match="increasing times"):
        limiter(np.array([0.01]), row.copy(), row.copy(), row.copy())


def test_a_replan_over_the_rated_acceleration_is_sent_within_it():
    """``v002:right_high->left_low`` of the ``dynamic`` family (not evadable): a re-plan on the moving obstacle
    asked for 39.8 rad/s² of joint 5 (rated 15) at t = 2.33 s, more than the clock's continuous σ can scale."""
    rec = dynamic_record("v002:right_high->left_low")
    assert rec["evadable"] is False
    assert rec["limited"] > 0  # the filter acted
    assert max(rec["peaks"]["acceleration"]) <= 1.0 and max(rec["peaks"]["jerk"]) <= 1.0, rec["peaks"]
    assert "reference" not in rec["reason"], rec["reason"]
