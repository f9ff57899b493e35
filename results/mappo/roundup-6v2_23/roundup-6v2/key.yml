run_key: e75eea5f3da2681b
config:
  algo: mappo
  env: roundup-6v2
  seed: 1.0
  n_timesteps: 3600000.0
  hyperparams:
    policy: MlpPolicy
    n_envs: 256.0
    n_steps: 50.0
    batch_size: 3200.0
    n_epochs: 10.0
    learning_rate: 0.001
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
    policy_kwargs:
      embed_dim: 64.0
      n_heads: 4.0
      net_arch:
      - 128.0
  env_kwargs:
    reward_coverage: 10.0
    observe_search: true
  view: null
  start:
    init_actor:
      run: ba03f23954a6cec1
      model: roundup-4v1.zip
