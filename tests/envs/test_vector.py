"""The env's own vector env (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``):
sub-env i replays a single env of seed s + i bit for bit across autoresets, whatever the thread
count; equal to gymnasium's SyncVectorEnv in every autoreset mode; bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import make, make_vec
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers import TimeLimit

from irw_gym.envs.vector import CoupledBogieVectorEnv, available_cores

from .common import ENV_ID, SHORT_CURVE
from .test_fast_path import assert_bits_equal

# episodes of 12 control steps: several autoresets within a short test
KW = {"scenario": "random", "max_episode_time_s": 0.24, "observation_mode": "full"}


def vec(n: int, **kw) -> CoupledBogieVectorEnv:
    return make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **{**KW, **kw})


def actions(n_envs: int, steps: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.1, 1.1, (steps, n_envs, 2)).astype(np.float32)


def single_replay(seed: int, acts: np.ndarray, **kw) -> list:
    """What sub-env i of a NEXT_STEP vector env must return: a single env reset with ``seed``,
    stepped with ``acts``, reset (no seed) on the step after an episode's end."""
    env = make(ENV_ID, **{**KW, **kw})
    out = [env.reset(seed=seed)]
    ended = False
    for a in acts:
        if ended:
            obs, info = env.reset()
            out.append((obs, 0.0, False, False, info))
            ended = False
        else:
            obs, r, te, tr, info = env.step(a)
            out.append((obs, r, te, tr, info))
            ended = te or tr
    env.close()
    return out


def sub_env_record(venv, seed, acts) -> list[list]:
    """Per sub-env: its reset and step results, sliced out of the vector results."""
    obs, infos = venv.reset(seed=seed)
    n = venv.num_envs
    per = [[(obs[i], _slice_info(infos, i))] for i in range(n)]
    for a in acts:
        obs, r, te, tr, infos = venv.step(a)
        for i in range(n):
            per[i].append((obs[i], float(r[i]), bool(te[i]), bool(tr[i]), _slice_info(infos, i)))
    return per


def _slice_info(infos: dict, i: int) -> dict:
    """Sub-env i's info from vector infos (keys whose mask is set for it)."""
    out = {}
    for k, v in infos.items():
        if k.startswith("_"):
            continue
        if isinstance(v, dict):
            out[k] = _slice_info(v, i)
        elif infos[f"_{k}"][i]:
            x = v[i]
            out[k] = x.item() if isinstance(x, np.generic) else x
    return out


def _same(a, b, path=""):
    """Bitwise equality of results, numbers compared as float64 bits (vector infos hold numpy scalars)."""
    if isinstance(a, tuple):
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{path}[{k}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), (path, a.keys() ^ b.keys())
        for k in a:
            _same(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), (path, a, b)
    elif isinstance(a, float):
        assert np.float64(a).tobytes() == np.float64(b).tobytes(), (path, a, b)
    else:
        assert a == b, (path, a, b)


@pytest.mark.parametrize("num_threads", [1, 2, 3])
def test_sub_env_i_replays_the_single_env_of_seed_s_plus_i(num_threads):
    n, steps, seed = 3, 40, 11
    acts = actions(n, steps)
    venv = vec(n, num_threads=num_threads)
    assert venv.num_threads == min(num_threads, n)
    per = sub_env_record(venv, seed, acts)
    venv.close()
    ends = 0
    for i in range(n):
        ref = single_replay(seed + i, acts[:, i])
        assert len(ref) == len(per[i])
        for k, (got, want) in enumerate(zip(per[i], ref)):
            _same(got, want, f"sub-env {i} call {k}")
        ends += sum(1 for r in ref[1:] if r[2] or r[3])
    assert ends >= 6  # several episodes each: the replay holds across autoresets


def test_a_list_of_seeds_and_the_same_seed_twice():
    acts = np.repeat(actions(1, 15), 2, axis=1)  # the same actions for both sub-envs
    a = sub_env_record(vec(2), [5, 5], acts)
    _same(tuple(a[0]), tuple(a[1]))  # the same seed, the same episodes
    b = sub_env_record(vec(2), 4, acts)
    _same(tuple(b[1]), tuple(a[0]))  # 4 + 1 = 5
    with pytest.raises(ValueError, match="num_envs = 2"):
        vec(2).reset(seed=[1, 2, 3])


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_equals_gymnasiums_sync_vector_env(mode):
    """Against gymnasium's SyncVectorEnv of the same env (gymnasium 1.4 has no checker of vector
    envs; its data_equivalence compares every output, infos with their masks included); its
    sub-envs pass gymnasium's env checker."""
    sync = make_vec(ENV_ID, num_envs=3, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **KW)
    ours = vec(3, autoreset_mode=mode)
    assert ours.metadata["autoreset_mode"] is mode
    assert ours.single_observation_space == sync.single_observation_space
    assert ours.single_action_space == sync.single_action_space
    assert ours.observation_space == sync.observation_space and ours.action_space == sync.action_space
    check_env(ours.envs[0].unwrapped, skip_render_check=True)
    assert data_equivalence(ours.reset(seed=3), sync.reset(seed=3), exact=True)
    acts = actions(3, 30, seed=1)
    finals = 0
    for a in acts:
        got, want = ours.step(a), sync.step(a)
        assert data_equivalence(got, want, exact=True)
        finals += int("final_obs" in got[4])
    assert finals > 0 if mode is AutoresetMode.SAME_STEP else finals == 0
    sync.close(), ours.close()


def test_disabled_autoreset_and_reset_mask():
    sync = make_vec(ENV_ID, num_envs=2, vectorization_mode="sync",
                    vector_kwargs={"autoreset_mode": AutoresetMode.DISABLED}, **KW)
    ours = vec(2, autoreset_mode="Disabled")
    assert data_equivalence(ours.reset(seed=0), sync.reset(seed=0), exact=True)
    acts = actions(2, 40)
    resets = 0
    for a in acts:
        got, want = ours.step(a), sync.step(a)
        assert data_equivalence(got, want, exact=True)
        ended = got[2] | got[3]
        if ended.any():
            with pytest.raises(RuntimeError, match="reset_mask"):
                ours.step(a)  # an ended sub-env is not stepped
            mask = np.array(ended)
            assert data_equivalence(ours.reset(options={"reset_mask": mask}),
                                    sync.reset(options={"reset_mask": mask}), exact=True)
            resets += 1
    assert resets >= 2
    with pytest.raises(ValueError, match="reset_mask"):
        ours.reset(options={"reset_mask": np.zeros(2, dtype=bool)})


def test_spaces_infos_and_time_limit():
    venv = vec(4)
    assert venv.single_observation_space.shape == (88,) and venv.observation_space.shape == (4, 88)
    assert venv.single_action_space.shape == (2,) and venv.action_space.shape == (4, 2)
    assert all(isinstance(e, TimeLimit) and e._max_episode_steps == 6000 for e in venv.envs)  # make_vec's
    obs, infos = venv.reset(seed=0)
    assert obs.dtype == np.float32 and venv.observation_space.contains(obs)
    obs2, r, te, tr, infos = venv.step(np.zeros((4, 2), np.float32))
    assert r.dtype == np.float64 and te.dtype == np.bool_ and tr.dtype == np.bool_
    assert infos["attack_angle_rad"].shape == (4, 8) and infos["_attack_angle_rad"].all()
    assert infos["reward_terms"]["wear"].shape == (4,) and infos["reward_terms"]["_wear"].all()
    assert infos["scenario"].dtype == object and infos["flange_contact"].dtype == np.bool_
    assert not np.shares_memory(obs, obs2)
    venv.close()
    bare = CoupledBogieVectorEnv(1, scenario=SHORT_CURVE)  # no max_episode_steps: the env's own limits only
    assert bare.envs[0] is bare.envs[0].unwrapped


def test_bad_actions_are_refused_naming_the_shape_and_change_nothing():
    venv, ref = vec(2, scenario=SHORT_CURVE), vec(2, scenario=SHORT_CURVE)
    venv.reset(seed=0), ref.reset(seed=0)
    good = np.full((2, 2), 0.3, np.float32)
    with pytest.raises(ValueError, match=r"shape \(2, 2\).*got shape \(2,\)"):
        venv.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match=r"shape \(2, 2\).*got shape \(3, 2\)"):
        venv.step(np.zeros((3, 2), np.float32))
    bad = good.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"\(2, 2\) must be finite.*\[1\]"):
        venv.step(bad)
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        venv.step("left")
    assert data_equivalence(venv.step(good), ref.step(good), exact=True)  # nothing was stepped before


def test_bad_arguments_are_refused():
    for kw, needle in (({"num_envs": 0}, "num_envs must be an integer in \\[1, 4096\\]"),
                       ({"num_threads": 0}, "num_threads must be an integer in \\[1, 256\\]"),
                       ({"autoreset_mode": "sometimes"}, "autoreset_mode must be one of"),
                       ({"env_wrapper": 3}, "env_wrapper")):
        with pytest.raises(ValueError, match=needle):
            CoupledBogieVectorEnv(**{"num_envs": 2, **kw})
    with pytest.raises(ValueError, match="scenario"):
        CoupledBogieVectorEnv(2, scenario="no_such_scenario")


def test_thread_pool_is_sized_from_the_cores_and_close_releases_it():
    venv = CoupledBogieVectorEnv(8)
    assert venv.num_threads == min(available_cores(), 8)
    venv.reset(seed=0)
    venv.step(np.zeros((8, 2), np.float32))
    venv.close()
    venv.close()  # twice is fine
    assert venv.closed and venv._pool is None
    with pytest.raises(RuntimeError, match="closed"):
        venv.step(np.zeros((8, 2), np.float32))


def test_wrapper_call_get_and_set_attr():
    seen = []

    def wrap(env, index):
        seen.append(index)
        return env

    venv = vec(3, env_wrapper=wrap)
    assert seen == [0, 1, 2]
    assert venv.get_attr("dt") == (0.02, 0.02, 0.02)
    venv.reset(seed=0)
    assert [c.shape for c in venv.call("action_to_command", np.zeros(2))] == [(2,)] * 3
    venv.set_attr("sensor_noise_std", [0.0, 0.1, 0.2])
    assert venv.get_attr("sensor_noise_std") == (0.0, 0.1, 0.2)
    with pytest.raises(ValueError, match="num_envs = 3"):
        venv.set_attr("sensor_noise_std", [0.0])


def test_rgb_array_frames_per_sub_env():
    venv = vec(2, render_mode="rgb_array", render_width=64, render_height=48)
    venv.reset(seed=0)
    frames = venv.render()
    assert len(frames) == 2 and all(f.shape == (48, 64, 3) for f in frames)
    venv.close()
