# MADDPG (agent-centred critic) on the roundup presets (rl-baselines3-zoo format; agent-steps).
# The default block is the first recipe (GCMSA's training settings); roundup-3v1 is tuned, with the
# same tuner and budget as GCMSA and TD3 (docs/notebook/2026-12-15-tuning-and-roundup-3v1.md), and the other presets take
# its block untuned, as GCMSA does.
# On the two-target presets the critic is narrowed to keep its size within 1.5x of GCMSA's
# (python benchmarks/model_sizes.py).
default:
  policy: MlpPolicy
  n_envs: 8
  learning_rate: !!float 1e-3
  learning_starts: 5000
  batch_size: 256
  gamma: 0.95
  tau: 0.01
  policy_kwargs: "dict(net_arch=[192, 192])"
roundup-3v1:
  # Tuned (the Optuna study results/tuning/maddpg/optuna/maddpg_roundup-3v1); the same block as
  # GCMSA's, so both train with identical hyperparameters: see docs/notebook/2026-12-15-tuning-and-roundup-3v1.md.
  n_timesteps: !!float 1.2e6
  n_envs: 8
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
  # Not tuned here: roundup-3v1's block, transferred (the same for GCMSA and MADDPG).
  n_envs: 8
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
  policy_kwargs: "dict(net_arch=dict(pi=[192, 192], qf=[128, 128]))"
roundup-8v2:
  n_timesteps: !!float 3.2e6
  # Not tuned here: roundup-3v1's block, transferred (the same for GCMSA and MADDPG).
  n_envs: 8
  learning_rate: !!float 1.955e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
  policy_kwargs: "dict(net_arch=dict(pi=[192, 192], qf=[128, 128]))"
