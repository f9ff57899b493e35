success_rate: 0.86
timesteps: 0
