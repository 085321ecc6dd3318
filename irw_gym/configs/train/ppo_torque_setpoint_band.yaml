# PPO, torque mode, the SETPOINT residual with the latched flange gate and the ATTACK-ANGLE
# test of ppo_torque_setpoint_alpha.yaml, the test made a BAND: an experiment (docs/control.md
# section 11, "A band on the attack angle"), not the shipped policies' config. Everything as
# ppo_torque_setpoint_alpha.yaml but `residual_flange_lock_alpha_max_mrad: 12.0`: the gate opens
# on a pair only once both of its wheelsets have run beyond 4.5 mm on one side for 1 s with their
# estimated attack angles between 5 and 12 mrad on average over that second, and a locked pair
# whose mean grows beyond 12 mrad is shut for the rest of the curve. On the envelope suite the
# attack-angle seeds gained on feedback only where the locked pairs' mean ran at a median of
# <= 10.4 mrad and lost where it ran at 12-23 mrad (tight curves at walking pace, heavy cant
# excess): there the kick does not free a wheelset.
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
  residual_flange_lock_alpha_mrad: 5.0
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
