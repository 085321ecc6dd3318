# PPO, torque mode, a SETPOINT residual over the sensor-only `feedback` controller with a LATCHED
# flange gate: an experiment (docs/control.md section 11), not the shipped policies' config.
# Everything as ppo_torque_setpoint.yaml (the policy's action moves the PI's setpoint, radial +
# 0.02 rad x action x sign(curvature) per coupled pair, a decision every 25 env steps, sigma 20 mrad,
# priced 0.05 per env step, the envelope with its plant deviations and sensor randomisation) but
# the gate: residual_flange_lock instead of the lateral-displacement ramp. The residual acts on a
# pair only from the moment both of its wheelsets have run beyond 4.5 mm on the same side for
# 1 s, and stays on until both are back within 3 mm for 1 s (agents.feedback.GATE_LOCK): taking
# one wheelset off the flange, which is what the setpoint is for, does not shut it, and one
# wheelset thrown to its flange by an irregularity does not open it (the ramp's failure on rough
# tread-running track, section 11).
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
  residual_flange_lock: true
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
