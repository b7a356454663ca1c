"""PPO training of reaching policies (paper §2.3): presets, policy, checkpoints."""

from .checkpoint import latest_checkpoint, load_checkpoint
from .policy import PolicyHandle, load_policy
from ..ppo_presets import PPO_PRESETS, PPOHyperparams, resolve
from .train import train_policy

__all__ = ["PPO_PRESETS", "PPOHyperparams", "PolicyHandle", "latest_checkpoint", "load_checkpoint", "load_policy", "resolve", "train_policy"]
