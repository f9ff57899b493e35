success_rate: 0.0
timesteps: 320000
