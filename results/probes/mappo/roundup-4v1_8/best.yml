success_rate: 0.78
timesteps: 3020800
