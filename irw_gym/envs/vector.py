"""``irw_gym/CoupledBogie-v0``'s own vector env: N trains in one process over a thread pool.

::

    import gymnasium as gym
    import irw_gym

    envs = gym.make_vec("irw_gym/CoupledBogie-v0", num_envs=4, vectorization_mode="vector_entry_point",
                        scenario="random")           # the env's kwargs, as for gym.make
    obs, infos = envs.reset(seed=0)                   # sub-env i gets the seed 0 + i
    obs, rewards, terminations, truncations, infos = envs.step(envs.action_space.sample())

Each sub-env is a :class:`~irw_gym.envs.steering.CoupledBogieEnv` (with gymnasium's
``TimeLimit`` when ``max_episode_steps`` is given; ``make_vec`` passes the registered 6000).
A step runs the sub-envs on ``num_threads`` threads (default: the cores this process may
use, ``os.sched_getaffinity``; at most ``num_envs``), the calling thread taking the first
share: the physics of a control period is one compiled call that releases the GIL
(:mod:`irw_gym.physics.stepper`), and the rest of a step is one compiled readout plus a few
numpy calls (:mod:`irw_gym.physics.readout`), so the threads overlap almost all of the work.
The actions are checked once for the whole batch (shape ``(num_envs, n_couplings)``,
finite: ``ValueError`` naming the shape otherwise); observations, rewards and flags are
written into fresh batch arrays; infos are Gymnasium vector infos (a dict of arrays with
``_key`` masks, the same as ``SyncVectorEnv`` builds).

Sub-env ``i`` is its own env with its own random generator, and nothing is shared between
threads (each simulator has its own MjModel/MjData and kernel buffers; resets, which build a
model, are done one at a time), so sub-env ``i`` reset with seed ``s`` replays a single env
``gym.make(..., **kwargs)`` reset with seed ``s`` bit for bit, episode after episode across
autoresets (tests/envs/test_vector.py).

Autoreset (``metadata["autoreset_mode"]``, Gymnasium 1.x conventions, kwarg
``autoreset_mode``): ``NEXT_STEP`` (default: the step after an episode's end resets that
sub-env, ignores its action and returns its first observation with reward 0 and both flags
False), ``SAME_STEP`` (the ending step resets at once; the ended episode's last observation
and info are in ``infos["final_obs"]`` / ``infos["final_info"]``), ``DISABLED`` (reset ended
sub-envs with ``reset(options={"reset_mask": mask})``). The SB3 adapter
(:class:`agents.vec_env.SB3VecEnv`) drives it in ``SAME_STEP`` mode.

``env_wrapper(env, index) -> env`` (optional) wraps each sub-env (``irw-train`` adds its
residual-controller wrapper and SB3's ``Monitor``); with it, sub-env ``i`` replays the same
wrapped single env.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor, wait
from typing import Any, Callable, Sequence

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from gymnasium.wrappers import TimeLimit

from .steering import CoupledBogieEnv

MAX_THREADS = 256
MAX_ENVS = 4096

# Building a simulator compiles a MuJoCo model from its spec; MuJoCo does not document its
# compiler as thread-safe, so autoresets on worker threads take this lock (they are rare).
_RESET_LOCK = threading.Lock()


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity; ``os.cpu_count()`` where unknown)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return max(os.cpu_count() or 1, 1)


def _check_int(name: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not (lo <= int(value) <= hi):
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")
    return int(value)


class CoupledBogieVectorEnv(VectorEnv):
    """``num_envs`` :class:`CoupledBogieEnv` stepped together on a thread pool (module docstring).

    Parameters: ``num_envs`` (1..4096); ``max_episode_steps`` (gymnasium's ``TimeLimit`` on
    every sub-env; None: only the env's own limits); ``autoreset_mode`` (an
    :class:`~gymnasium.vector.AutoresetMode` or its value, default ``NEXT_STEP``);
    ``num_threads`` (1..256, default :func:`available_cores`; capped at ``num_envs``;
    1 steps every sub-env in the calling thread); ``env_wrapper`` (``(env, index) -> env``);
    every other keyword argument is the env's (:class:`CoupledBogieEnv`).
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, *, max_episode_steps: int | None = None,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, num_threads: int | None = None,
                 env_wrapper: Callable[[gym.Env, int], gym.Env] | None = None, **env_kwargs: Any) -> None:
        self.num_envs = _check_int("num_envs", num_envs, 1, MAX_ENVS)
        if max_episode_steps is not None:
            max_episode_steps = _check_int("max_episode_steps", max_episode_steps, 1, 10**9)
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in AutoresetMode]}, "
                             f"got {autoreset_mode!r}") from None
        threads = available_cores() if num_threads is None else _check_int("num_threads", num_threads, 1, MAX_THREADS)
        self.num_threads = min(threads, self.num_envs)
        if env_wrapper is not None and not callable(env_wrapper):
            raise ValueError(f"env_wrapper must be a callable (env, index) -> env, got {env_wrapper!r}")
        self.max_episode_steps = max_episode_steps
        self.env_kwargs = dict(env_kwargs)
        self.envs: list[gym.Env] = []
        for i in range(self.num_envs):
            env: gym.Env = CoupledBogieEnv(**env_kwargs)
            if max_episode_steps is not None:
                env = TimeLimit(env, max_episode_steps)
            if env_wrapper is not None:
                env = env_wrapper(env, i)
            self.envs.append(env)
        first = self.envs[0]
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = first.unwrapped.render_mode
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode,
                         "render_fps": first.unwrapped.metadata.get("render_fps")}
        self._action_shape = (self.num_envs, *self.single_action_space.shape)
        self._obs_shape = (self.num_envs, *self.single_observation_space.shape)
        self._obs_dtype = self.single_observation_space.dtype
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._observations = np.zeros(self._obs_shape, dtype=self._obs_dtype)
        # the sub-envs of each thread (contiguous shares; the calling thread takes the first)
        bounds = np.linspace(0, self.num_envs, self.num_threads + 1).round().astype(int)
        self._shares = [range(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:])]
        self._pool: ThreadPoolExecutor | None = None
        # per-step results of the sub-envs (filled by the threads)
        n = self.num_envs
        self._infos: list[dict] = [{} for _ in range(n)]
        self._reset_infos: list[dict | None] = [None] * n
        self._final_obs: list[np.ndarray | None] = [None] * n

    # ------------------------------------------------------------------ reset ------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset the sub-envs: ``seed`` None (random), an int (sub-env i gets seed + i) or a
        list of ``num_envs`` seeds; ``options`` go to every sub-env, except
        ``options["reset_mask"]`` (a bool array of shape ``(num_envs,)``: reset only those)."""
        self._check_open()
        seeds = self._seeds(seed)
        options = dict(options) if options is not None else None
        mask = None
        if options is not None and "reset_mask" in options:
            mask = options.pop("reset_mask")
            if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise ValueError(f"options['reset_mask'] must be a numpy bool array of shape ({self.num_envs},), "
                                 f"got {mask!r}")
            if not mask.any():
                raise ValueError("options['reset_mask'] must select at least one sub-env")
        infos: dict[str, Any] = {}
        reset_infos = []
        for i in range(self.num_envs):
            if mask is not None and not mask[i]:
                continue
            obs, info = self.envs[i].reset(seed=seeds[i], options=options)
            self._observations[i] = obs
            self._autoreset[i] = False
            reset_infos.append((i, info))
        if mask is None:
            infos = self._vector_infos([info for _, info in reset_infos])
        else:
            for i, info in reset_infos:
                infos = self._add_info(infos, info, i)
        return self._observations.copy(), infos

    def _seeds(self, seed) -> list:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: a list of seeds must have num_envs = {self.num_envs} entries, got {len(seeds)}")
        return seeds

    # ------------------------------------------------------------------ step -------------
    def step(self, actions):
        """One control step of every sub-env (autoreset per ``autoreset_mode``)."""
        obs, rewards, terminations, truncations = self._step(actions)
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            done = np.flatnonzero(terminations | truncations)
            infos = self._vector_infos([self._reset_infos[i] if self._final_obs[i] is not None else self._infos[i]
                                        for i in range(self.num_envs)])
            for i in done:
                infos = self._add_info(infos, {"final_obs": self._final_obs[i], "final_info": self._infos[i]}, int(i))
        else:
            infos = self._vector_infos(self._infos)
        return obs, rewards, terminations, truncations, infos

    def check_actions(self, actions) -> np.ndarray:
        """The batch of actions as float64, shape ``(num_envs, n_couplings)``, finite (else ValueError)."""
        shape = self._action_shape
        try:
            a = np.asarray(actions, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"actions must be an array of shape {shape} (one row per sub-env) with values in "
                             f"[-1, 1], got {actions!r}") from None
        if a.shape != shape:
            raise ValueError(f"actions must have shape {shape} (one row per sub-env, one entry per coupling), "
                             f"got shape {a.shape}")
        bad = ~np.isfinite(a)
        if bad.any():
            rows = sorted({int(r) for r in np.argwhere(bad)[:, 0]})
            raise ValueError(f"actions of shape {shape} must be finite (no NaN/inf); not in the rows of sub-envs {rows}")
        return a

    def _step(self, actions):
        """Step every sub-env; returns (obs, rewards, terminations, truncations) and leaves the
        step infos in ``_infos``, the reset infos and final observations (SAME_STEP) in
        ``_reset_infos`` / ``_final_obs``."""
        self._check_open()
        a = self.check_actions(actions)
        n = self.num_envs
        out = (np.empty(self._obs_shape, dtype=self._obs_dtype), np.zeros(n, dtype=np.float64),
               np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_))
        self._run(self._step_share, a, out)
        obs, rewards, terminations, truncations = out
        self._observations = obs
        if self.autoreset_mode is not AutoresetMode.SAME_STEP:
            np.logical_or(terminations, truncations, out=self._autoreset)
        return obs.copy(), rewards, terminations, truncations

    def _step_share(self, share: range, a: np.ndarray, out) -> None:
        obs_out, rew_out, term_out, trunc_out = out
        mode = self.autoreset_mode
        envs, infos, reset_infos, final_obs = self.envs, self._infos, self._reset_infos, self._final_obs
        for i in share:
            env = envs[i]
            reset_infos[i] = final_obs[i] = None
            if self._autoreset[i]:
                if mode is AutoresetMode.DISABLED:
                    raise RuntimeError(f"sub-env {i} has ended its episode and autoreset is disabled: reset it with "
                                       "reset(options={'reset_mask': mask})")
                with _RESET_LOCK:  # NEXT_STEP: this step resets it (its action is ignored)
                    obs, info = env.reset()
                infos[i] = info
                obs_out[i] = obs
                continue
            obs, r, te, tr, info = env.step(a[i])
            infos[i] = info
            rew_out[i] = r
            term_out[i] = te
            trunc_out[i] = tr
            if mode is AutoresetMode.SAME_STEP and (te or tr):
                final_obs[i] = obs
                with _RESET_LOCK:
                    obs, reset_infos[i] = env.reset()
            obs_out[i] = obs

    def _run(self, fn, *args) -> None:
        """fn(share, *args) for every thread's share of the sub-envs, the first in this thread;
        waits for all before raising the first error."""
        shares = self._shares
        if len(shares) == 1:
            fn(shares[0], *args)
            return
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=len(shares) - 1, thread_name_prefix="irw_gym-vector")
        futures = [self._pool.submit(fn, share, *args) for share in shares[1:]]
        error = None
        try:
            fn(shares[0], *args)
        except BaseException as exc:  # noqa: BLE001 - re-raised below, after the other threads
            error = exc
        for f in futures:
            try:
                f.result()
            except BaseException as exc:  # noqa: BLE001 - e.g. Ctrl-C while waiting: still wait for all
                error = error or exc
        if error is not None:
            wait(futures)  # no thread is left stepping a sub-env
            raise error

    # ------------------------------------------------------------------ infos ------------
    def _vector_infos(self, infos: list[dict]) -> dict[str, Any]:
        """Gymnasium vector infos of one info dict per sub-env (what ``_add_info`` builds, in
        one pass per key when every sub-env has the same keys)."""
        n = len(infos)
        keys = infos[0].keys()
        if n != self.num_envs or any(info.keys() != keys for info in infos[1:]):
            out: dict[str, Any] = {}
            for i, info in enumerate(infos):
                out = self._add_info(out, info, i)
            return out
        return _stack_infos(infos, keys, n, self._add_info)

    # ------------------------------------------------------------------ the rest ---------
    def render(self) -> tuple | None:
        """The sub-envs' frames (``render_mode="rgb_array"``)."""
        return tuple(env.render() for env in self.envs)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call method ``name`` of every sub-env (or read the attribute), as SyncVectorEnv does."""
        results = []
        for env in self.envs:
            f = env.get_wrapper_attr(name)
            results.append(f(*args, **kwargs) if callable(f) else f)
        return tuple(results)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        return self.call(name)

    def set_attr(self, name: str, values: list | tuple | Any) -> None:
        """Set attribute ``name`` of the sub-envs: one value for all, or a list/tuple of num_envs values."""
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr: values must be one value or a list of num_envs = {self.num_envs} values, "
                             f"got {len(values)}")
        for env, value in zip(self.envs, values):
            env.set_wrapper_attr(name, value)

    def close_extras(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        for env in self.envs:
            env.close()

    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError("the vector env is closed")

    def __repr__(self) -> str:
        return (f"CoupledBogieVectorEnv(num_envs={self.num_envs}, num_threads={self.num_threads}, "
                f"autoreset_mode={self.autoreset_mode.value})")


def _stack_infos(infos: list[dict], keys, n: int, add_info) -> dict[str, Any]:
    """Vector infos when every dict has ``keys``: per key an array typed as ``VectorEnv._add_info``
    types it (a Python/numpy scalar: an array of its type; an ndarray: shape (n, *shape) of its
    dtype; a dict: recursively; anything else: an object array) and an all-True mask. Scalars
    of one type are stacked in one array (one row per key), the masks too."""
    values: dict[str, Any] = {}
    scalars: dict[Any, list[str]] = {}  # dtype -> keys
    for key in keys:
        v0 = infos[0][key]
        if isinstance(v0, dict):
            sub = [info[key] for info in infos]
            sub_keys = v0.keys()
            if all(isinstance(d, dict) and d.keys() == sub_keys for d in sub):
                values[key] = _stack_infos(sub, sub_keys, n, add_info)
            else:
                part: dict[str, Any] = {}
                for i, d in enumerate(sub):
                    part = add_info(part, d, i)
                values[key] = part
        elif type(v0) in (int, float, bool) or isinstance(v0, np.number):
            scalars.setdefault(type(v0), []).append(key)
            values[key] = None
        else:
            arr = np.zeros((n, *v0.shape), dtype=v0.dtype) if isinstance(v0, np.ndarray) \
                else np.full(n, None, dtype=object)
            for i, info in enumerate(infos):
                arr[i] = info[key]
            values[key] = arr
    for dtype, group in scalars.items():
        block = np.array([[info[k] for k in group] for info in infos], dtype=dtype).T.copy()
        for k, row in zip(group, block):
            values[k] = row
    masks = np.ones((len(values), n), dtype=np.bool_)
    out: dict[str, Any] = {}
    for (key, v), mask in zip(values.items(), masks):
        out[key] = v
        out[f"_{key}"] = mask
    return out
