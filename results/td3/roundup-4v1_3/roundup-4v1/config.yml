policy: MlpPolicy
n_timesteps: 1600000.0
n_envs: 8
learning_rate: 0.002327
learning_starts: 5000
batch_size: 512
gamma: 0.98
tau: 0.01
noise_type: normal
noise_std: 0.0385
policy_kwargs: dict(net_arch=[64, 64])
train_freq: 1
gradient_steps: 1
