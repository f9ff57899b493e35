view: as-4v1
layout_env: roundup-4v1
reexpressed: 'The model was saved as a roundup-6v2-layout GCMSA whose actor carried the options nearest_target_only=True,
  length_scale=1.6, nearest_teammates=3, pursuit_capacity=4; those are the view as-4v1 now, and model.zip is the
  same actor weights in a roundup-4v1-layout model (its critic is untrained: the zero-shot transfer never trained
  one), which gives the same actions through the view (tests/test_views.py).'
hyperparams:
  policy: MlpPolicy
  n_envs: 8
  learning_rate: 0.001955
  learning_starts: 5000
  batch_size: 512
  gamma: 0.98
  tau: 0.01
  alpha: 0.5
  lambda_scd: 0.2
  beta: 0.8
  policy_kwargs: dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8)
  n_timesteps: 2400000.0
  train_freq: 1
  gradient_steps: 1
  noise_type: normal
  noise_std: 0.187
  critic_warmup: 0
args:
  algo: gcmsa
  env: roundup-6v2
  n_timesteps: 0
  seed: 1
  log_folder: results
  hyperparams:
    critic_warmup: 0
    policy_kwargs: dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8)
  env_kwargs: {}
  hyperparams_folder: null
  eval_freq: 1
  eval_episodes: 50
  n_eval_envs: 50
  save_freq: 50000
  save_replay_buffer: true
  trained_agent: null
  init_actor: results/gcmsa/roundup-4v1_21/roundup-4v1_averaged_from_1200000.zip
  tensorboard_log: null
  progress: false
  device: cpu
  torch_threads: 1
  verbose: 1
  uuid: false
