# PPO as parameter-shared independent learners on the roundup view (rl-baselines3-zoo format;
# agent-steps). SB3's defaults with one rollout of 256 steps per slot: not tuned yet.
default:
  policy: MlpPolicy
  n_timesteps: !!float 1.2e6
  n_envs: 8
  n_steps: 256
  batch_size: 256
  gamma: 0.95
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(net_arch=[64, 64])"
roundup-4v1:
  n_timesteps: !!float 1.6e6
roundup-6v2:
  n_timesteps: !!float 2.4e6
roundup-8v2:
  n_timesteps: !!float 3.2e6
