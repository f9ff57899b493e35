# From Optuna study 'gcmsa_roundup-3v1': trial 8, the best of 9 trials (8 complete, 1 pruned),
# 300,000 agent-steps per trial; success rate 0.98 (team reward -44.1) over 50 held-out episodes, value 0.9846.
# Keys drawn from the search space: batch_size, gamma, learning_rate, n_envs, noise_std, noise_type.
roundup-3v1: {policy: MlpPolicy, n_envs: 8, learning_rate: 0.0023271063439261413,
  learning_starts: 5000, batch_size: 512, gamma: 0.98, tau: 0.01, alpha: 0.5, lambda_scd: 0.2,
  beta: 0.8, policy_kwargs: 'dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8)',
  n_timesteps: 1200000.0, train_freq: 1, gradient_steps: 1, noise_type: normal, noise_std: 0.038535881011829115}
