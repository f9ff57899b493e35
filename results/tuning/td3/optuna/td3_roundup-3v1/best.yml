# From Optuna study 'td3_roundup-3v1': trial 6, the best of 9 trials (7 complete, 2 pruned),
# 300,000 agent-steps per trial; success rate 0.22 (team reward -184.1) over 50 held-out episodes, value 0.2235.
# Keys drawn from the search space: batch_size, gamma, learning_rate, n_envs, noise_std, noise_type.
roundup-3v1: {policy: MlpPolicy, n_timesteps: 1200000.0, n_envs: 8, learning_rate: 0.0023271063439261413,
  learning_starts: 5000, batch_size: 512, gamma: 0.98, tau: 0.01, noise_type: normal,
  noise_std: 0.038535881011829115, policy_kwargs: 'dict(net_arch=[64, 64])', train_freq: 1,
  gradient_steps: 1}
