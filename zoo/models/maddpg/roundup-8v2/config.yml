hyperparams:
  policy: MlpPolicy
  n_envs: 8
  learning_rate: 0.001955
  learning_starts: 5000
  batch_size: 512
  gamma: 0.98
  tau: 0.01
  policy_kwargs: dict(net_arch=dict(pi=[192, 192], qf=[128, 128]))
  n_timesteps: 3200000.0
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
args:
  algo: maddpg
  env: roundup-8v2
  n_timesteps: 3200000
  seed: 2
  log_folder: results
  hyperparams: {}
  env_kwargs: {}
  hyperparams_folder: null
  eval_freq: 320000
  eval_episodes: 50
  n_eval_envs: 50
  save_freq: 100000
  save_replay_buffer: true
  trained_agent: null
  init_actor: null
  tensorboard_log: null
  progress: false
  device: cpu
  torch_threads: 1
  verbose: 1
  uuid: false
