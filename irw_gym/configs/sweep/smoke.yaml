# irw-sweep: a smoke sweep to try the machinery in about half a minute: the shipped torque-mode
# PPO config (configs/train/ppo_torque.yaml) cut down to 256 steps on the short paper curve at
# 10 Hz (96 steps an episode), two seeds: 2 Ray Tune trials.
#   irw-sweep --sweep smoke --out runs/sweep_smoke
name: smoke
description: ppo_torque, 256 steps on paper_curve_short at 10 Hz, 2 seeds
config: ppo_torque
seeds: [0, 1]
set:
  n_envs: 1
  checkpoint_freq: 0
  env_kwargs.scenario: paper_curve_short
  env_kwargs.control_frequency_hz: 10.0
  hyperparams.n_steps: 64
  hyperparams.batch_size: 64
  hyperparams.n_epochs: 1
total_timesteps: 256
