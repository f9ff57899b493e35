success_rate: 0.04
timesteps: 480000
