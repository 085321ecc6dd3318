# PPO, stiffness mode, the SETPOINT residual of ppo_torque_setpoint_band6.yaml over
# `feedback_stiffness` (agents/feedback.py, no passive spring: coupling single_axle): the same
# latched flange gate and 6-12 mrad attack-angle band, the same +-20 mrad relative-yaw setpoints
# held for 25 decisions, here reached by the semi-active coupling stiffness instead of a torque
# (a stiffness only resists the relative yaw: it holds a setpoint only where the plant's own yaw
# moment pushes the pair beyond it; scripts/setpoint_kick.py on this file, docs/control.md
# section 11). Everything else as the torque file.
default:
  algo: ppo
  policy: MlpPolicy
  n_envs: 8
  total_timesteps: 24000   # decisions (SB3 counts the wrapper's steps): 600 000 env steps
  seed: 0
  checkpoint_freq: 0
  validation:
    every_steps: 8000      # decisions
    scenarios: 6
  torch_threads: 1
  num_threads: 1          # the vector env in the training thread: seeds run side by side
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
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: 0.0
    ortho_init: true
  hyperparams:
    learning_rate: 0.0003
    n_steps: 32            # decisions x 8 envs = 256 decisions (6400 env steps, 128 s simulated) per update
    batch_size: 64
    n_epochs: 10
    gamma: 0.9             # per decision (0.5 s): a horizon of about 5 s
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
irw_gym/CoupledBogie-v0:
  env_kwargs:
    scenario: random        # the operating envelope (configs/envelope.yaml)
    vary_parameters: true   # its plant deviations, told to no controller
    randomize_sensors: true # per-episode sensor noise, bias and delay
    action_mode: stiffness
    coupling: single_axle
    observation_mode: sensors
    control_frequency_hz: 50.0
