success_rate: 0.2
timesteps: 723456
