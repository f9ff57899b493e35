# From Optuna study 'maddpg_roundup-3v1': trial 8, the best of 10 trials (8 complete, 2 pruned),
# 300,000 agent-steps per trial; success rate 0.94 (team reward -93.2) over 50 held-out episodes, value 0.9442.
# Keys drawn from the search space: batch_size, gamma, learning_rate, n_envs, noise_std, noise_type.
roundup-3v1: {policy: MlpPolicy, n_envs: 8, learning_rate: 0.001954654846975033, learning_starts: 5000,
  batch_size: 512, gamma: 0.98, tau: 0.01, policy_kwargs: 'dict(net_arch=[192, 192])',
  n_timesteps: 1200000.0, train_freq: 1, gradient_steps: 1, noise_type: normal, noise_std: 0.18665029419700346}
