# PPO, torque mode, residual RL over the sensor-only `feedback` controller (agents/feedback.py),
# trained on the operating envelope (configs/envelope.yaml: scenario random, plant deviations,
# per-episode sensor noise, bias and delay). Policy action 0 = feedback; the residual's
# authority is +-3 kN m (action_scale 0.2 of the 15 kN m actuator), on curves only
# (residual_curves_only: on tangent track the eq.-(7) spring acts alone), fading out as a
# wheelset of the pair nears its flange (residual_flange_fade_m: from 2.5 mm to 4.5 mm of
# measured lateral displacement; flange contact begins at 5-6.5 mm, where the base acts
# alone), and priced in the reward (residual_penalty 0.05 x mean(gated action^2): a residual
# is used only where it earns more than that). Its seeds were the shipped learned_torque until
# 2026-12-25 (agents/pretrained/README.md, "Earlier policies"); the shipped one is now trained with
# ppo_torque_setpoint_band6.yaml.
default:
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
  residual_base: feedback
  residual_curves_only: true
  residual_flange_fade_m: [0.0025, 0.0045]
  residual_penalty: 0.05
  action_scale: 0.2
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: tanh
    log_std_init: -2.0
    ortho_init: true
  hyperparams:
    learning_rate: 0.0003
    n_steps: 512           # x 8 envs = 4096 steps (82 s simulated) per update
    batch_size: 512
    n_epochs: 8
    gamma: 0.995           # 4 s horizon: a flange escape takes about 1 s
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
