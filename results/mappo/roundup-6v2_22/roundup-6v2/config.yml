policy: MlpPolicy
n_timesteps: 2400000.0
n_envs: 256
n_steps: 50
batch_size: 3200
n_epochs: 10
learning_rate: 0.001
gamma: 0.98
gae_lambda: 0.95
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
policy_kwargs: dict(embed_dim=64, n_heads=4, net_arch=[128])
env_kwargs:
  reward_coverage: 10.0
  observe_search: true
