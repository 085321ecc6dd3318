# irw-sweep: the shipped torque-mode PPO config (configs/train/ppo_torque.yaml, residual on
# 'classical') over three seeds and two learning rates: 6 Ray Tune trials, one irw-train run each.
#   irw-sweep --sweep ppo_torque_seeds --out runs/sweep_ppo_torque
#   irw-sweep --resume runs/sweep_ppo_torque        (after Ctrl-C: finished trials are kept)
# Keys: see agents/sweep.py. Dotted keys name entries of the training config.
name: ppo_torque_seeds
description: PPO torque residual, 3 seeds x 2 learning rates
config: ppo_torque          # a packaged training config (or a YAML path, relative to this file)
seeds: [0, 1, 2]
grid:
  hyperparams.learning_rate: [3e-4, 1e-4]
total_timesteps: 200000     # per trial
resources: {cpus: 1}        # ppo_torque steps its 4 envs in one process (vec_env: dummy)
reward_window: 10           # the reported mean reward: the last 10 episodes
