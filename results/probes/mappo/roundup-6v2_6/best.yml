success_rate: 0.26
timesteps: 0
