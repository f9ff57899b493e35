success_rate: 0.6
timesteps: 420000
