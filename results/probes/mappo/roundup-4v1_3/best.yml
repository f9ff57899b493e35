success_rate: 0.34
timesteps: 1200384
