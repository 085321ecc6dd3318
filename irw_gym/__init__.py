"""irw_gym: active steering of railway vehicles with independently rotating wheels (IRW).

``import irw_gym`` registers the Gymnasium environments (``irw_gym/CoupledBogie-v0``) with
``gymnasium.register`` when gymnasium is installed (with the env's own vector env as the
``vector_entry_point``: ``gymnasium.make_vec(id, num_envs=N)`` steps N trains in one process
on a thread pool, :mod:`irw_gym.envs.vector`). The physics (``irw_gym.physics``) never
needs gymnasium: without it installed, ``import irw_gym`` and the physics work and only the
registration is skipped. Registration is idempotent (:func:`register_envs` may be called
again, e.g. after ``gymnasium.registry`` was cleared).
"""

from __future__ import annotations

__version__ = "0.1.0"

ENV_IDS = ("irw_gym/CoupledBogie-v0",)
MAX_EPISODE_STEPS = 6000
"""Registered ``max_episode_steps`` of CoupledBogie-v0: the env's own default time limit,
120 s at the default 50 Hz control rate (gymnasium's TimeLimit / TimeAwareObservation)."""


def register_envs() -> bool:
    """Register every irw_gym environment id with gymnasium (idempotent); False without gymnasium."""
    try:
        import gymnasium
    except ImportError:
        return False
    if ENV_IDS[0] not in gymnasium.registry:
        gymnasium.register(
            id=ENV_IDS[0],
            entry_point="irw_gym.envs.steering:CoupledBogieEnv",
            vector_entry_point="irw_gym.envs.vector:CoupledBogieVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )
    return True


register_envs()
