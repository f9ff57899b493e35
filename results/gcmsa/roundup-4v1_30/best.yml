success_rate: 0.98
timesteps: 320000
