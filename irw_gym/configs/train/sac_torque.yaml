# SAC, torque mode, residual on the passive eq.-(7) spring. Same layout as ppo_torque.yaml.
default:
  algo: sac
  policy: MlpPolicy
  n_envs: 1
  vec_env: vector
  total_timesteps: 200000
  seed: 0
  checkpoint_freq: 50000
  torch_threads: 1
  normalize:
    norm_obs: true
    norm_reward: false
    clip_obs: 10.0
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: relu
    log_std_init: -2.0
  hyperparams:
    learning_rate: 0.0003
    buffer_size: 200000
    learning_starts: 2000
    batch_size: 256
    tau: 0.01
    gamma: 0.98
    train_freq: 8
    gradient_steps: 4
    ent_coef: auto_0.05
irw_gym/CoupledBogie-v0:
  env_kwargs:
    scenario: random
    action_mode: torque
    coupling: coupled_eq7
    observation_mode: sensors
    control_frequency_hz: 50.0
