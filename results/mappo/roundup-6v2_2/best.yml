success_rate: 0.04
timesteps: 1440000
