success_rate: 0.28
timesteps: 1320048
