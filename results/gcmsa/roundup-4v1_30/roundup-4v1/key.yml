run_key: ba57c2d846ba8498
config:
  algo: gcmsa
  env: roundup-4v1
  seed: 0.0
  n_timesteps: 1600000.0
  hyperparams:
    policy: MlpPolicy
    n_envs: 8.0
    learning_rate: 0.001955
    learning_starts: 5000.0
    batch_size: 512.0
    gamma: 0.98
    tau: 0.01
    alpha: 0.0
    lambda_scd: 0.0
    beta: 0.0
    policy_kwargs:
      embed_dim: 64.0
      net_arch:
      - 128.0
      n_heads: 4.0
      latent_dim: 8.0
    train_freq: 1.0
    gradient_steps: 1.0
    noise_type: normal
    noise_std: 0.187
  env_kwargs: {}
  view: null
  start: null
