success_rate: 0.54
timesteps: 0
