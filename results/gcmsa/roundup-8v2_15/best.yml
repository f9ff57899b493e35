success_rate: 0.94
timesteps: 0
