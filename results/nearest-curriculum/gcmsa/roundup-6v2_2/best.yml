success_rate: 0.36
timesteps: 180000
