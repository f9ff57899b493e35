success_rate: 0.48
timesteps: 1200000
