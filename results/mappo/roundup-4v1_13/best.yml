success_rate: 0.68
timesteps: 2165760
