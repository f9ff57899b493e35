policy: MlpPolicy
n_envs: 8
learning_rate: 0.001955
learning_starts: 5000
batch_size: 512
gamma: 0.98
tau: 0.01
alpha: 0.0
lambda_scd: 0.0
beta: 0.0
policy_kwargs: dict(embed_dim=64, net_arch=[128], n_heads=4, latent_dim=8)
n_timesteps: 1600000.0
train_freq: 1
gradient_steps: 1
noise_type: normal
noise_std: 0.187
