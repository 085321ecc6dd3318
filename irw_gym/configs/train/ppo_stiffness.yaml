# PPO, stiffness mode: the commanded stiffness replaces the mechanism spring (coupling: single_axle,
# range 0..3 x eq. 7). Residual RL on 'classical_stiffness' (the cant-deficiency stiffness schedule
# commanded directly): env action = classical_stiffness + 0.3 x policy action (+-0.45 x eq. 7).
# RL Zoo layout: 'default:' merged with the section of the env id (yaml.safe_load; nothing is evaluated).
# Keys: see agents/train.py.  Shipped policy agents/pretrained/learned_stiffness.* (README there).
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
  residual_base: classical_stiffness
  action_scale: 0.3
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -1.2     # start at the schedule, std 0.3 x 0.3 x 1.5 eq. 7 = 0.135 x eq. 7
    ortho_init: true
  hyperparams:
    learning_rate: 0.0003
    n_steps: 512           # x 4 envs = 2048 steps (41 s simulated) per update
    batch_size: 256
    n_epochs: 8
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
irw_gym/CoupledBogie-v0:
  env_kwargs:
    scenario: random        # the env's training sampler (held-out radii/speeds excluded)
    action_mode: stiffness
    coupling: single_axle
    observation_mode: sensors
    control_frequency_hz: 50.0
