success_rate: 0.14
timesteps: 1260672
