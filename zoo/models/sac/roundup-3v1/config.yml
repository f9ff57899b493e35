hyperparams:
  policy: MlpPolicy
  n_timesteps: 1200000.0
  n_envs: 8
  learning_rate: 0.002327
  learning_starts: 5000
  batch_size: 512
  gamma: 0.98
  tau: 0.01
  policy_kwargs: dict(net_arch=[64, 64])
  train_freq: 1
  gradient_steps: 1
args:
  algo: sac
  env: roundup-3v1
  n_timesteps: 1200000
  seed: 0
  log_folder: results
  hyperparams: {}
  env_kwargs: {}
  hyperparams_folder: null
  eval_freq: 120000
  eval_episodes: 50
  n_eval_envs: 50
  save_freq: 100000
  save_replay_buffer: true
  trained_agent: null
  tensorboard_log: null
  progress: false
  device: cpu
  torch_threads: 1
  verbose: 1
  uuid: false
