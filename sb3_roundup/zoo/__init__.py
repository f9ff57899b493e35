"""The zoo: hyperparameter files, training runs with checkpoints and resume, in the rl-baselines3-zoo way."""
