algo: ppo
policy: MlpPolicy
n_envs: 8
total_timesteps: 300000
seed: 0
checkpoint_freq: 100000
validation:
  every_steps: 75000
  scenarios: 6
torch_threads: 1
residual_base: feedback_stiffness
residual_curves_only: true
residual_flange_fade_m:
- 0.0025
- 0.0045
residual_penalty: 0.05
action_scale: 0.2
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
policy_kwargs:
  net_arch:
  - 128
  - 128
  activation_fn: tanh
  log_std_init: -2.0
  ortho_init: true
hyperparams:
  learning_rate: 0.0003
  n_steps: 512
  batch_size: 512
  n_epochs: 8
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
env_kwargs:
  scenario: random
  vary_parameters: true
  randomize_sensors: true
  action_mode: stiffness
  coupling: single_axle
  observation_mode: sensors
  control_frequency_hz: 50.0
vec_env: vector
env_id: irw_gym/CoupledBogie-v0
