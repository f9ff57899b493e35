"""Torch modules: soft attention, Gaussian goal cognitions, GCMSA and MADDPG actors and critics."""

from sb3_roundup.policies.gcmsa import GCMSAPolicy
from sb3_roundup.policies.maddpg import MADDPGPolicy

__all__ = ["GCMSAPolicy", "MADDPGPolicy"]
