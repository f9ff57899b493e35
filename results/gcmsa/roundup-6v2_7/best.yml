success_rate: 0.52
timesteps: 0
