success_rate: 0.02
timesteps: 3600000
