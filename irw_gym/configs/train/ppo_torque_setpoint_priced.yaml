# PPO, torque mode, the setpoint residual of ppo_torque_setpoint.yaml priced ten times higher
# (residual_penalty 0.5 per env step x mean((gate x action)^2)) and explored more narrowly
# (log_std_init -1: a standard deviation of 7.4 mrad instead of 20): an experiment of
# docs/control.md section 11, whether a policy that pays more for acting acts only where a
# held setpoint clearly pays (the setpoint seeds held large setpoints on tread-running curves
# whose irregularity opened the flange gate). Everything else as ppo_torque_setpoint.yaml.
# Section 11's three seeds of this file were stopped with Ctrl-C after 24 480 of these 40 000
# decisions (the model is saved on an interrupt), for time.
default:
  algo: ppo
  policy: MlpPolicy
  n_envs: 8
  total_timesteps: 40000   # decisions (SB3 counts the wrapper's steps): 1 000 000 env steps
  seed: 0
  checkpoint_freq: 0
  validation:
    every_steps: 8000      # decisions
    scenarios: 6
  torch_threads: 1
  num_threads: 1          # the vector env in the training thread: three seeds run side by side
  residual_base: feedback
  residual_curves_only: true
  residual_flange_ramp_m: [0.0045, 0.0055]
  residual_penalty: 0.5
  residual_hold_steps: 25
  residual_setpoint_rad: 0.02
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: -1.0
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
