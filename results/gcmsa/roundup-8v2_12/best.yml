success_rate: 0.56
timesteps: 0
