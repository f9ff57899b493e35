success_rate: 0.9
timesteps: 0
