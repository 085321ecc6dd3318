# PPO, torque mode, residual RL: on the passive eq.-(7) spring AND on the 'classical' controller
# (cant-deficiency stiffness schedule, agents/controllers.py): policy action 0 = classical; the
# residual's authority is +-3 kN m (action_scale 0.2) on top (see agents/pretrained/README.md).
# RL Zoo layout: 'default:' merged with the section of the env id (yaml.safe_load; nothing is evaluated).
# Keys: see agents/train.py.  Not the shipped policy's config (agents/pretrained/README.md).
default:
  algo: ppo
  policy: MlpPolicy
  n_envs: 4
  vec_env: vector         # all envs in the one training process, their physics on a thread per core
                          # (num_threads: 1 for one core per run; dummy / subproc: SB3's)
  total_timesteps: 400000
  seed: 0
  checkpoint_freq: 50000
  torch_threads: 1
  residual_base: classical  # env action = classical + 0.2 x policy action
  action_scale: 0.2         # policy action 1 = 3 kN m of residual torque
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -1.6     # start at action 0 = classical, std 0.2 x 0.2 x 15 kN m = 0.6 kN m
    ortho_init: true
  hyperparams:
    learning_rate: 0.0003
    n_steps: 512           # x 4 envs = 2048 steps (41 s simulated) per update
    batch_size: 256
    n_epochs: 8
    gamma: 0.99            # 2 s horizon (restoring takes 3-8 s)
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
irw_gym/CoupledBogie-v0:
  env_kwargs:
    scenario: random        # the env's training sampler (held-out radii/speeds excluded)
    action_mode: torque
    coupling: coupled_eq7
    observation_mode: sensors
    control_frequency_hz: 50.0
