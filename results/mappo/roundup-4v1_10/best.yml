success_rate: 0.6
timesteps: 1684480
