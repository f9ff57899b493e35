hyperparams:
  policy: MlpPolicy
  n_envs: 8
  learning_rate: 0.001
  learning_starts: 5000
  batch_size: 256
  gamma: 0.95
  tau: 0.01
  policy_kwargs: dict(net_arch=[192, 192])
  n_timesteps: 1200000.0
args:
  algo: maddpg
  env: roundup-3v1
  n_timesteps: 400000
  seed: 0
  log_folder: /work/runs
  hyperparams: {}
  env_kwargs: {}
  hyperparams_folder: null
  eval_freq: 25000
  eval_episodes: 50
  n_eval_envs: 50
  save_freq: 50000
  save_replay_buffer: true
  trained_agent: null
  tensorboard_log: null
  progress: false
  device: cpu
  torch_threads: 1
  verbose: 1
  uuid: false
