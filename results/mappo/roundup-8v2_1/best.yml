success_rate: 0.1
timesteps: 2880000
