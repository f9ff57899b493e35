"""GCMSA and MADDPG as Stable-Baselines3 off-policy algorithms, and the joint replay buffer."""

from sb3_roundup.algorithms.gcmsa import GCMSA
from sb3_roundup.algorithms.joint_buffer import JointReplayBuffer, JointReplayBufferSamples
from sb3_roundup.algorithms.maddpg import MADDPG

__all__ = ["GCMSA", "MADDPG", "JointReplayBuffer", "JointReplayBufferSamples"]
