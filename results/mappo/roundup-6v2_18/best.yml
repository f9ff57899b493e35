success_rate: 0.34
timesteps: 1443840
