policy: MlpPolicy
n_envs: 4
learning_rate: 0.0002045
learning_starts: 5000
batch_size: 512
gamma: 0.95
tau: 0.01
policy_kwargs: dict(net_arch=[192, 192])
n_timesteps: 1200000.0
train_freq: 1
gradient_steps: 1
noise_type: normal
noise_std: 0.0472
