algo: ppo
policy: MlpPolicy
n_envs: 8
total_timesteps: 24000
seed: 0
checkpoint_freq: 0
validation:
  every_steps: 8000
  scenarios: 6
torch_threads: 1
num_threads: 1
residual_base: feedback_stiffness
residual_curves_only: true
residual_flange_lock: true
residual_flange_lock_alpha_mrad: 6.0
residual_flange_lock_alpha_max_mrad: 12.0
residual_penalty: 0.05
residual_hold_steps: 25
residual_setpoint_rad: 0.02
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
policy_kwargs:
  net_arch:
  - 128
  - 128
  activation_fn: tanh
  log_std_init: 0.0
  ortho_init: true
hyperparams:
  learning_rate: 0.0003
  n_steps: 32
  batch_size: 64
  n_epochs: 10
  gamma: 0.9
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
