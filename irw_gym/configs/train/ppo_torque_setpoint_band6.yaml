# PPO, torque mode, the SETPOINT residual with the latched flange gate and the attack-angle BAND
# of ppo_torque_setpoint_band.yaml, its lower edge at 6 mrad instead of 5 (docs/control.md
# section 11, "A band on the attack angle"): the gate opens on a pair only once both of its
# wheelsets have run beyond 4.5 mm on one side for 1 s with their estimated attack angles between
# 6 and 12 mrad on average over that second. The 6 mrad edge was chosen on the robustness curves
# (R 100 m nominal and R 100 m at -20 % k_sx), where the 5-12 mrad seeds opened the gate just
# above 5 mrad and no setpoint paid; the 5-12 mrad seeds run under a 6 mrad gate gained on the
# envelope suite and both held-out draws. Everything else as ppo_torque_setpoint_band.yaml.
# The shipped agents/pretrained/learned_torque.zip is the median of the three seeds run with
# this file (agents/pretrained/README.md).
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
  residual_base: feedback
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
    action_mode: torque
    coupling: coupled_eq7
    observation_mode: sensors
    control_frequency_hz: 50.0
