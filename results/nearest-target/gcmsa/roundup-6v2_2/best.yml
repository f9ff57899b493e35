success_rate: 0.46
timesteps: 480000
