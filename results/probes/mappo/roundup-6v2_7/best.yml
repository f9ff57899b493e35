success_rate: 0.3
timesteps: 241152
