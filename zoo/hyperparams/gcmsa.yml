# GCMSA on the roundup presets (rl-baselines3-zoo format; step counts are agent-steps).
# The first recipe, as measured in docs/algorithms.md (benchmarks/easy_learning.py --setting full):
# not tuned yet. n_timesteps is the paper's budget, 2000 episodes of 200 steps x N UAVs.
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
  n_timesteps: !!float 1.2e6
roundup-4v1:
  n_timesteps: !!float 1.6e6
roundup-6v2:
  n_timesteps: !!float 2.4e6
roundup-8v2:
  n_timesteps: !!float 3.2e6
