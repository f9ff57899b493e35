success_rate: 0.38
timesteps: 0
