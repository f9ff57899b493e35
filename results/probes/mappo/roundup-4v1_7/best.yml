success_rate: 0.74
timesteps: 3020800
