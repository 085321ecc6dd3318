"""Termination (derailment, divergence) with their flags; truncation (track end, time limit)."""

from __future__ import annotations

import numpy as np
import pytest

from irw_gym.envs import termination
from irw_gym.physics import contact as K

from .common import SHORT_TANGENT, make


def _run_to_end(env, seed=0, action=None, max_steps=2000):
    env.reset(seed=seed)
    a = np.zeros(2, np.float32) if action is None else action
    for k in range(max_steps):
        obs, r, term, trunc, info = env.step(a)
        assert env.observation_space.contains(obs)
        if term or trunc:
            return k + 1, r, term, trunc, info
    raise AssertionError("episode did not end")


def test_forced_derailment_terminates_with_flag():
    env = make(scenario="derail_test")
    n, r, term, trunc, info = _run_to_end(env)
    assert term and not trunc
    assert info["derailed"] and not info["diverged"]
    assert info["termination_reason"].startswith("derailed")
    assert info["reward_terms"]["derailment"] == -1.0
    assert r <= -env.unwrapped.reward_weights["derailment"]
    assert n * env.unwrapped.dt < 1.5


def test_nadal_criterion_sustained_over_2_m():
    """Y/Q above the Nadal limit on one wheel derails only once sustained over 2 m travelled."""
    env = make(scenario=SHORT_TANGENT)
    env.reset(seed=0)
    u = env.unwrapped
    sim = u.sim
    real = sim.step
    high = {"on": False}

    def patched(n=1, raise_on_divergence=False):
        # the lateral force of the right wheel of wheelset 3 as the kernel's output: every
        # reader of the state (wheel_quantities, the env's readout) sees it
        ok = real(n, raise_on_divergence)
        if high["on"]:
            w = 2 * 3 + 1
            sim.out_w[w, K.OW_Y] = 1.05 * u.termination.nadal_limit * sim.out_w[w, K.OW_Q]
            assert sim.wheel_quantities()["Y_over_Q"][3, 1] > u.termination.nadal_limit
        return ok

    sim.step = patched
    for _ in range(5):
        assert not env.step(np.zeros(2, np.float32))[2]
    high["on"] = True
    s0 = sim.wheelset_s()[0]
    for k in range(100):
        _, _, term, _, info = env.step(np.zeros(2, np.float32))
        travelled = sim.wheelset_s()[0] - s0
        if term:
            break
        assert travelled < termination.NADAL_DISTANCE_M + 1e-9
    assert term and info["derailed"] and "Nadal" in info["termination_reason"]
    assert termination.NADAL_DISTANCE_M <= travelled < termination.NADAL_DISTANCE_M + 0.3
    assert info["nadal_limit"] == pytest.approx(1.3416, abs=1e-3)  # 70 deg, mu = 0.3


def test_divergence_from_absurd_parameters():
    params = {"simulation": {"timestep_s": 2e-3}, "contact": {"track_stiffness_N_per_m": 1e11}}
    env = make(scenario=dict(SHORT_TANGENT, initial_offset_m=0.01), vehicle_params=params, control_frequency_hz=50)
    assert env.unwrapped.n_substeps == 10
    _, r, term, trunc, info = _run_to_end(env)
    assert term and not trunc and info["diverged"]
    assert info["termination_reason"].startswith("diverged")
    assert env.observation_space.contains(env.unwrapped._observation())
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(np.zeros(2))
    env.reset(seed=0)  # a new episode works again


def test_divergence_from_patched_simulator():
    env = make()
    env.reset(seed=0)
    sim = env.unwrapped.sim

    def broken_step(n=1, raise_on_divergence=False):
        sim.diverged = True
        sim.divergence_reason = "non-finite contact state"
        return False

    sim.step = broken_step
    obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
    assert term and info["diverged"] and not info["derailed"]
    assert np.isfinite(r) and env.observation_space.contains(obs)


def test_truncation_at_track_end():
    env = make(scenario=SHORT_TANGENT)
    _, _, term, trunc, info = _run_to_end(env)
    assert trunc and not term and info["termination_reason"] == "end of track"
    assert not info["derailed"] and not info["diverged"]


def test_truncation_at_time_limit():
    env = make(max_episode_time_s=0.5)
    n, _, term, trunc, info = _run_to_end(env)
    assert trunc and not term and info["termination_reason"] == "time limit"
    assert n == 25
