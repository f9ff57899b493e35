success_rate: 0.66
timesteps: 0
