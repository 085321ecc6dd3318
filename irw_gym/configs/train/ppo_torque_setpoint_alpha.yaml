# PPO, torque mode, the SETPOINT residual with the LATCHED flange gate of ppo_torque_setpoint_lock.yaml,
# the lock also needing the ATTACK ANGLE that wears the flange: an experiment (docs/control.md
# section 11), not the shipped policies' config. Everything as ppo_torque_setpoint_lock.yaml but
# `residual_flange_lock_alpha_mrad: 5.0` and a budget of 24 000 decisions (where the lock seeds
# were stopped): the gate opens on a pair only once both of its wheelsets have run beyond
# 4.5 mm on one side for 1 s AND their attack angles, estimated from the frames' yaw sensors, are
# at least 5 mrad on average over that second (section 12's test). A pair running on its tread
# next to the flange (a few newtons of wear, small attack angles) keeps the gate shut: there, any
# setpoint move, of either sign and as small as 2 mrad, tips both wheelsets into a flange state
# that holds itself after the setpoint is taken back (the second draw's env01, 9 N -> 13 kN).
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
