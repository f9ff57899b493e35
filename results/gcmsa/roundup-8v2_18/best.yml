success_rate: 0.88
timesteps: 0
