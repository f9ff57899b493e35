# SB3 TD3 as parameter-shared independent learners on the roundup view (rl-baselines3-zoo format;
# agent-steps). The default block is the settings of benchmarks/easy_learning.py; roundup-3v1 is
# tuned, with the same tuner and budget as GCMSA and MADDPG (docs/notebook/2026-12-15-tuning-and-roundup-3v1.md).
default:
  policy: MlpPolicy
  n_timesteps: !!float 1.2e6
  n_envs: 8
  learning_rate: !!float 1e-3
  learning_starts: 5000
  batch_size: 256
  gamma: 0.95
  tau: 0.01
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[64, 64])"
roundup-3v1:
  # Tuned (the Optuna study results/tuning/td3/optuna/td3_roundup-3v1): see docs/notebook/2026-12-15-tuning-and-roundup-3v1.md.
  n_envs: 8
  learning_rate: !!float 2.327e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_std: 0.0385
roundup-4v1:
  n_timesteps: !!float 1.6e6
  # Not tuned here: roundup-3v1's block, transferred (as GCMSA's and MADDPG's are).
  n_envs: 8
  learning_rate: !!float 2.327e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_std: 0.0385
roundup-6v2:
  n_timesteps: !!float 2.4e6
roundup-8v2:
  n_timesteps: !!float 3.2e6
