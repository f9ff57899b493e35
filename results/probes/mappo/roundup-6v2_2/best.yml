success_rate: 0.16
timesteps: 482304
