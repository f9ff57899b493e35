success_rate: 0.8
timesteps: 0
