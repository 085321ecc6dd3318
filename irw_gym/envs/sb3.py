"""An SB3 ``VecEnv`` on the env's own vector env (needs stable-baselines3: the ``train`` extra).

::

    from irw_gym.envs.sb3 import SB3VecEnv
    from stable_baselines3 import PPO

    venv = SB3VecEnv.make(num_envs=4, scenario="random")        # or SB3VecEnv(a vector env)
    model = PPO("MlpPolicy", venv).learn(10_000)

:class:`SB3VecEnv` drives a :class:`~irw_gym.envs.vector.CoupledBogieVectorEnv` in its
``SAME_STEP`` autoreset mode and speaks SB3's VecEnv conventions (those of SB3 2.x's
``DummyVecEnv``): ``reset()`` returns the observations only and uses the seeds of
:meth:`seed` (sub-env i: seed + i) and the options of ``set_options`` once; ``step`` resets
an ended sub-env at once and returns ``dones``, one info dict per sub-env with
``infos[i]["terminal_observation"]`` (the ended episode's last observation) and
``infos[i]["TimeLimit.truncated"]`` (truncated and not terminated); the first observation's
info goes to ``reset_infos[i]``; ``get_attr`` / ``set_attr`` / ``env_method`` /
``env_is_wrapped`` act on the (wrapped) sub-envs. VecNormalize, VecMonitor and the
algorithms take it as any VecEnv.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from .vector import CoupledBogieVectorEnv


class SB3VecEnv(VecEnv):
    """SB3's VecEnv interface on a :class:`CoupledBogieVectorEnv` (module docstring)."""

    def __init__(self, venv: CoupledBogieVectorEnv) -> None:
        if not isinstance(venv, CoupledBogieVectorEnv):
            raise TypeError(f"SB3VecEnv needs a CoupledBogieVectorEnv, got {type(venv).__name__}")
        if venv.autoreset_mode is not AutoresetMode.SAME_STEP:
            raise ValueError(f"SB3VecEnv needs the vector env's autoreset_mode {AutoresetMode.SAME_STEP.value!r} "
                             f"(SB3 resets in the step that ends an episode), got {venv.autoreset_mode.value!r}")
        self.venv = venv
        self.envs = venv.envs
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)

    @classmethod
    def make(cls, num_envs: int = 1, **kwargs: Any) -> "SB3VecEnv":
        """Build the vector env (``CoupledBogieVectorEnv(num_envs, autoreset_mode=SAME_STEP, **kwargs)``)
        and adapt it; ``kwargs`` are the vector env's and the env's (``max_episode_steps``,
        ``num_threads``, ``env_wrapper``, ``scenario``, ...)."""
        return cls(CoupledBogieVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **kwargs))

    def reset(self):
        venv = self.venv
        venv._check_open()
        for i, env in enumerate(self.envs):
            maybe_options = {"options": self._options[i]} if self._options[i] else {}
            obs, self.reset_infos[i] = env.reset(seed=self._seeds[i], **maybe_options)
            venv._observations[i] = obs
        venv._autoreset[:] = False
        self._reset_seeds()
        self._reset_options()
        return venv._observations.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        venv = self.venv
        obs, rewards, terminations, truncations = venv._step(self._actions)
        infos = venv._infos
        out = []
        for i in range(self.num_envs):
            info = infos[i]
            info["TimeLimit.truncated"] = bool(truncations[i] and not terminations[i])
            if venv._final_obs[i] is not None:
                info["terminal_observation"] = venv._final_obs[i]
                self.reset_infos[i] = venv._reset_infos[i]
            out.append(info)
        return obs, rewards.astype(np.float32), terminations | truncations, out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        return list(self.venv.render())

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [self.envs[i].get_wrapper_attr(attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for i in self._get_indices(indices):
            setattr(self.envs[i], attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        return [self.envs[i].get_wrapper_attr(method_name)(*method_args, **method_kwargs)
                for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        from stable_baselines3.common import env_util

        return [env_util.is_wrapped(self.envs[i], wrapper_class) for i in self._get_indices(indices)]
