success_rate: 0.58
timesteps: 0
