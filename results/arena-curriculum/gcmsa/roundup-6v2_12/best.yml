success_rate: 0.24
timesteps: 840048
