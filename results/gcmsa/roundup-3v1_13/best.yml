success_rate: 1.0
timesteps: 240000
