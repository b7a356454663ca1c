"""PPO's update as in OpenAI Spinning Up, the trainer the authors ran (paper §2.3, table 2; the authors' published trainer).

SB3's ``PPO.train`` steps actor and critic together from one summed loss, so its KL early
stop halts the critic with the actor. Under the paper's recipe (full batch, lr 3e-4, the
stop at 1.5 x 0.01) the actor's first step soon passes the limit: from about 2 M steps on
the update stopped after one step, the critic got one step per 10 000 samples instead of
80, and a 30 M-step run stalled at 7-10 cm (results/paper_preset/NOTES.md). Spinning Up
trains the two in turn: the actor up to ``n_epochs`` full-batch steps on the clipped
surrogate, each taken only while KL(old || new) <= 1.5 target_kl; then the critic always
``n_epochs`` full-batch steps on (V(s_t) - R_t)^2, R_t the discounted reward-to-go.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3 import PPO


def reward_to_go(rewards: np.ndarray, episode_starts: np.ndarray, gamma: float) -> np.ndarray:
    """R_t = r_t + gamma R_{t+1} within each episode; (n_steps, n_envs) arrays.

    The rollout's last step must end an episode (whole episodes per rollout, as the
    presets' n_steps and the lock-step env guarantee), so nothing is bootstrapped.
    """
    returns = np.zeros_like(rewards)
    following = np.zeros(rewards.shape[1], dtype=rewards.dtype)
    for t in range(rewards.shape[0] - 1, -1, -1):
        following = rewards[t] + gamma * following
        returns[t] = following
        following = following * (1.0 - episode_starts[t])
    return returns


class SpinningUpPPO(PPO):
    """SB3 PPO whose update is Spinning Up's (module docstring); the rollout, the GAE
    advantages and the saved zip are SB3's, so ``PPO.load`` reads its policies."""

    def train(self) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        buffer = self.rollout_buffer
        # Both ends: the first step must start episodes and the last must end them.
        if not (buffer.episode_starts[0].all() and np.all(self._last_episode_starts)):
            raise ValueError("the Spinning Up update needs rollouts of whole episodes (n_steps a multiple of T)")
        # The value target: SB3's TD(lambda) returns give way to the reward-to-go, shuffled
        # with the rest of the batch by get().
        buffer.returns[:] = reward_to_go(buffer.rewards, buffer.episode_starts, self.gamma)
        data = next(buffer.get(batch_size=None))  # the whole rollout, one batch
        advantages = data.advantages
        if self.normalize_advantage:
            advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)

        kl = clip_fraction = 0.0
        actor_steps = 0
        for _ in range(self.n_epochs):
            _, log_prob, _ = self.policy.evaluate_actions(data.observations, data.actions)
            kl = (data.old_log_prob - log_prob).mean().item()
            if self.target_kl is not None and kl > 1.5 * self.target_kl:
                break
            ratio = th.exp(log_prob - data.old_log_prob)
            clipped = th.clamp(ratio, 1 - clip_range, 1 + clip_range)
            loss_pi = -th.min(ratio * advantages, clipped * advantages).mean()
            clip_fraction = th.mean((th.abs(ratio - 1) > clip_range).float()).item()
            self._step(loss_pi)
            actor_steps += 1

        for _ in range(self.n_epochs):
            loss_v = ((self.policy.predict_values(data.observations).flatten() - data.returns) ** 2).mean()
            self._step(loss_v)
        self._n_updates += 1

        self.logger.record("train/approx_kl", kl)
        self.logger.record("train/clip_fraction", clip_fraction)
        self.logger.record("train/actor_steps", actor_steps)
        self.logger.record("train/value_loss", loss_v.item())
        self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _step(self, loss: th.Tensor) -> None:
        """One Adam step on ``loss``: only the parameters it reaches get a gradient, so the
        actor's and the critic's steps leave each other's Adam state alone."""
        self.policy.optimizer.zero_grad(set_to_none=True)
        loss.backward()  # type: ignore[no-untyped-call]  # torch's stub leaves Tensor.backward unannotated
        th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
        self.policy.optimizer.step()
