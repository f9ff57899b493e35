success_rate: 0.2
timesteps: 360960
