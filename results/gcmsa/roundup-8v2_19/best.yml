success_rate: 0.82
timesteps: 0
