# irw-sweep: an Optuna (TPE) search over PPO hyper-parameters of the shipped torque-mode config,
# maximising the mean reward of the last 10 training episodes (Ray Tune's OptunaSearch).
#   irw-sweep --sweep ppo_torque_optuna --out runs/optuna_ppo_torque
# randint: integers lo .. hi - 1; choice: one of the listed values.
name: ppo_torque_optuna
description: PPO torque residual, 16 trials of an Optuna search
config: ppo_torque
seeds: [0]                  # one seed per search; repeat the best point over seeds with a grid sweep
search: optuna
search_seed: 0              # seeds the sampler: the same sweep draws the same first points
num_samples: 16
space:
  hyperparams.learning_rate: {loguniform: [3e-5, 1e-3]}
  hyperparams.gamma: {uniform: [0.97, 0.995]}
  hyperparams.n_epochs: {randint: [4, 13]}
  hyperparams.clip_range: {choice: [0.1, 0.2, 0.3]}
  action_scale: {uniform: [0.1, 0.3]}
total_timesteps: 200000
resources: {cpus: 1}
max_concurrent: 2
