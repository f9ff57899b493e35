success_rate: 0.08
timesteps: 2240000
