# SAC as parameter-shared independent learners on the roundup view (rl-baselines3-zoo format;
# agent-steps). The default block is the off-policy settings shared with TD3's default; roundup-3v1
# takes TD3's tuned block (docs/notebook/2026-12-15-tuning-and-roundup-3v1.md), transferred untuned: SAC is a reference
# learner here, shipped for users to compare with, not one of the tuned comparison's algorithms.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1.2e6
  n_envs: 8
  learning_rate: !!float 1e-3
  learning_starts: 5000
  batch_size: 256
  gamma: 0.95
  tau: 0.01
  policy_kwargs: "dict(net_arch=[64, 64])"
roundup-3v1:
  n_envs: 8
  learning_rate: !!float 2.327e-3
  batch_size: 512
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
roundup-4v1:
  n_timesteps: !!float 1.6e6
roundup-6v2:
  n_timesteps: !!float 2.4e6
roundup-8v2:
  n_timesteps: !!float 3.2e6
