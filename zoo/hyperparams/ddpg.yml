# SB3 DDPG as parameter-shared independent learners on the roundup view (rl-baselines3-zoo format;
# agent-steps). The settings of benchmarks/easy_learning.py: not tuned yet.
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
roundup-4v1:
  n_timesteps: !!float 1.6e6
roundup-6v2:
  n_timesteps: !!float 2.4e6
roundup-8v2:
  n_timesteps: !!float 3.2e6
