success_rate: 1.0
timesteps: 480000
