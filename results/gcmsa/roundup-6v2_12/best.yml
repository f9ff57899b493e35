success_rate: 0.44
timesteps: 0
