success_rate: 0.72
timesteps: 2165760
