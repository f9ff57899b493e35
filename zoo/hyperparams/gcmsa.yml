# GCMSA on the roundup presets (rl-baselines3-zoo format; step counts are agent-steps).
# The default block is the first recipe, as measured in docs/algorithms.md (benchmarks/easy_learning.py
# --setting full); roundup-3v1 is tuned, with the same tuner and budget as MADDPG and TD3
# (docs/notebook/2026-12-15-tuning-and-roundup-3v1.md), and the other presets take its block untuned. n_timesteps is the
# paper's budget, 2000 episodes of 200 steps x N UAVs.
default:
  policy: MlpPolicy
  n_envs: 8
  learning_rate: !!float 1e-3
  learning_starts: 5000
  batch_size: 256
  gamma: 0.95
  tau: 0.01
  alpha: 0.5
  lambda_scd: 0.2
  beta: 0.8
  policy_kwargs: "dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8)"
roundup-3v1:
  # Tuned (the Optuna study results/tuning/gcmsa/optuna/gcmsa_roundup-3v1; the paper's alpha, lambda,
  # beta kept); the same block as MADDPG's: see docs/notebook/2026-12-15-tuning-and-roundup-3v1.md.
  n_timesteps: !!float 1.2e6
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
roundup-4v1:
  n_timesteps: !!float 1.6e6
  # Not tuned here: roundup-3v1's block, transferred (the same for GCMSA and MADDPG).
  n_envs: 8
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
roundup-6v2:
  n_timesteps: !!float 2.4e6
  # Not tuned here: roundup-3v1's block, transferred (the same for GCMSA and MADDPG). The 4v1-view
  # recipes (zoo/recipes/) play this preset with a roundup-4v1 model instead: see docs/results.md.
  n_envs: 8
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
roundup-8v2:
  n_timesteps: !!float 3.2e6
  # Not tuned here: roundup-3v1's block, transferred (the same for GCMSA and MADDPG). The 4v1-view
  # recipes (zoo/recipes/) play this preset with a roundup-4v1 model instead: see docs/results.md.
  n_envs: 8
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
