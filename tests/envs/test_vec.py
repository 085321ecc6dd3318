"""SB3 vectorised envs (Dummy and Subproc, 2 envs) and a short PPO run."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from .common import ENV_ID, SHORT_CURVE

KW = {"scenario": SHORT_CURVE}


@pytest.mark.parametrize("vec_cls", [DummyVecEnv, SubprocVecEnv])
def test_vec_envs(vec_cls):
    kwargs = {"start_method": "fork"} if vec_cls is SubprocVecEnv else None
    venv = make_vec_env(ENV_ID, n_envs=2, seed=0, env_kwargs=KW, vec_env_cls=vec_cls, vec_env_kwargs=kwargs)
    try:
        obs = venv.reset()
        assert obs.shape == (2, 32) and obs.dtype == np.float32
        for _ in range(10):
            obs, rew, done, infos = venv.step(np.zeros((2, 2), np.float32))
            assert rew.shape == (2,) and np.all(np.isfinite(rew))
            assert all("reward_terms" in i for i in infos)
        # the two sub-envs got different seeds -> different sensor noise
        assert not np.array_equal(obs[0], obs[1])
    finally:
        venv.close()


def test_vec_env_auto_reset_keeps_terminal_observation():
    venv = make_vec_env(ENV_ID, n_envs=2, seed=0, env_kwargs={"scenario": "paper_curve_short",
                                                                "max_episode_time_s": 0.2})
    venv.reset()
    for _ in range(10):
        _, _, done, infos = venv.step(np.zeros((2, 2), np.float32))
        if done.any():
            assert "terminal_observation" in infos[int(np.flatnonzero(done)[0])]
            assert infos[0]["TimeLimit.truncated"] if done[0] else True
            break
    else:
        raise AssertionError("no episode ended")
    venv.close()


def test_short_ppo_run():
    venv = make_vec_env(ENV_ID, n_envs=2, seed=0, env_kwargs=KW)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=2, seed=0, device="cpu", verbose=0)
    model.learn(total_timesteps=256)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (2, 2) and np.all(np.abs(action) <= 1.0)
    venv.close()


# ------------------------------------------------------------- the env's own vector env in SB3 --
def _monitored(env, index):
    from stable_baselines3.common.monitor import Monitor

    return Monitor(env)


def _pair(n: int, seed: int, kwargs: dict):
    """DummyVecEnv of make_vec_env (Monitor, seeds seed + i) and SB3VecEnv built the same way."""
    from irw_gym.envs.sb3 import SB3VecEnv

    dummy = make_vec_env(ENV_ID, n_envs=n, seed=seed, env_kwargs=kwargs)
    ours = SB3VecEnv.make(n, max_episode_steps=6000, env_wrapper=_monitored, **kwargs)
    ours.seed(seed)
    return dummy, ours


def _without_wall_time(infos):
    for info in infos:
        info.get("episode", {}).pop("t", None)  # Monitor's wall-clock time
    return infos


def test_sb3_adapter_steps_like_dummy_vec_env():
    """Same-step reset, terminal_observation, TimeLimit.truncated, reset_infos: as DummyVecEnv."""
    from gymnasium.utils.env_checker import data_equivalence

    kw = {"scenario": "paper_curve_short", "max_episode_time_s": 0.2, "observation_mode": "full"}
    dummy, ours = _pair(3, 7, kw)
    assert ours.observation_space == dummy.observation_space and ours.action_space == dummy.action_space
    assert np.array_equal(ours.reset(), dummy.reset())
    assert data_equivalence(ours.reset_infos, dummy.reset_infos)
    rng = np.random.default_rng(0)
    ended = truncated = 0
    for _ in range(25):
        a = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(a)
        o2, r2, d2, i2 = dummy.step(a)
        assert np.array_equal(o1, o2) and r1.dtype == r2.dtype and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        assert data_equivalence(_without_wall_time(i1), _without_wall_time(i2), exact=True)
        assert data_equivalence(ours.reset_infos, dummy.reset_infos, exact=True)
        ended += int(d1.sum())
        truncated += sum(i["TimeLimit.truncated"] for i in i1)  # episodes end at the 0.2 s limit
        assert all(("terminal_observation" in i) == d for i, d in zip(i1, d1))
    assert ended >= 3 and truncated == ended
    assert ours.get_attr("dt") == [0.02] * 3 and ours.env_is_wrapped(type(dummy.envs[0])) == [True] * 3
    ours.set_attr("sensor_noise_std", 0.0, indices=[1])
    assert ours.get_attr("sensor_noise_std", indices=[0, 1]) == [0.01, 0.0]
    assert [c.shape for c in ours.env_method("action_to_command", np.zeros(2), indices=2)] == [(2,)]
    ours.close(), dummy.close()


def test_sb3_adapter_needs_same_step_autoreset():
    from irw_gym.envs.sb3 import SB3VecEnv
    from irw_gym.envs.vector import CoupledBogieVectorEnv

    with pytest.raises(ValueError, match="SameStep"):
        SB3VecEnv(CoupledBogieVectorEnv(2, scenario=SHORT_CURVE))


def test_ppo_with_vec_normalize_learns_the_same_on_both():
    """PPO + VecNormalize on SB3VecEnv and on DummyVecEnv: the same transitions, hence the same
    normalisation statistics and the same policy, bit for bit."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    kw = {"scenario": "paper_curve_short", "max_episode_time_s": 0.5}
    params = []
    for venv in _pair(2, 3, kw):
        venv = VecNormalize(venv, gamma=0.98)
        model = PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, gamma=0.98, seed=0, device="cpu",
                    policy_kwargs={"net_arch": [8, 8]})
        model.learn(total_timesteps=128)
        params.append((venv.obs_rms.mean.copy(), venv.ret_rms.var.copy(),
                       torch.cat([p.detach().flatten() for p in model.policy.parameters()]).numpy()))
        venv.close()
    for a, b in zip(*params):
        assert np.array_equal(a, b)
