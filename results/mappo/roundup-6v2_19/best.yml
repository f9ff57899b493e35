success_rate: 0.22
timesteps: 360960
