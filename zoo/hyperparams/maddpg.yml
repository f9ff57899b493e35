# MADDPG (agent-centred critic) on the roundup presets (rl-baselines3-zoo format; agent-steps).
# The first recipe, the same training settings as GCMSA's (zoo/hyperparams/gcmsa.yml): not tuned yet.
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
  n_timesteps: !!float 1.2e6
roundup-4v1:
  n_timesteps: !!float 1.6e6
roundup-6v2:
  n_timesteps: !!float 2.4e6
  policy_kwargs: "dict(net_arch=dict(pi=[192, 192], qf=[128, 128]))"
roundup-8v2:
  n_timesteps: !!float 3.2e6
  policy_kwargs: "dict(net_arch=dict(pi=[192, 192], qf=[128, 128]))"
