"""PPO hyperparameters per preset (paper §2.3, table 2; paper §2.3, table 2; the authors' published trainer).

Each preset is a flat dict of JSON-able values; ``resolve`` merges it with the few
``TrainParams`` overrides (total steps, envs) into what ``train_policy`` uses and records.
SB3 names are kept where they exist (``n_steps``, ``batch_size`` ...); our additions are
``vf_lr_scale`` (critic lr / actor lr), ``lr_final_fraction`` (linear decay end point),
``normalize_obs`` (fixed input scaling inside the network, policy.ObsScaler),
``update`` (whose PPO update: "sb3" or "spinning_up", training/spinning_up.py),
``reward_scale`` (rewards multiplied before PPO sees them), ``ortho_init`` and
``effort_on`` (the effort term on the "clipped" control or the "raw" sampled action).
"""

from __future__ import annotations

from typing import Any

from .. import choices
from ..params import TrainParams

PPO_PRESETS: dict[str, dict[str, Any]] = {
    # The authors' Spinning Up recipe mapped onto SB3. Where SB3 differs, the comment says how.
    "paper": {
        "total_steps": 30_000_000,  # table 2: 3000 epochs x 10 000 steps
        # 100 envs x 100 steps = 10 000 steps per update = 100 whole episodes, as the code's
        # "epoch"; lock-step 100-step episodes never cut a rollout mid-episode.
        "n_envs": 100,
        "n_steps": 100,
        "batch_size": 10_000,  # full batch: one gradient step per pass, as Spinning Up
        # Spinning Up's update (training/spinning_up.py), not SB3's: per update the actor
        # takes up to n_epochs = 80 full-batch steps, stopping once KL(old || new), Spinning
        # Up's mean(logp_old - logp), passes 1.5 target_kl = 0.015; then the critic always
        # takes 80, on the discounted reward-to-go. SB3's update stops both together, and
        # under this recipe soon after one step: a 30 M-step run stalled at 7-10 cm.
        "update": "spinning_up",
        "n_epochs": 80,
        "target_kl": 0.01,
        "gamma": 0.99,
        "gae_lambda": 0.97,
        "clip_range": 0.2,
        # SB3 has one optimizer and one learning rate; we give the critic's parameter group
        # vf_lr_scale x the rate (1e-3 / 3e-4), so both of table 2's rates hold.
        "learning_rate": 3e-4,
        "lr_final_fraction": 1.0,  # constant, as Spinning Up
        "vf_lr_scale": 1e-3 / 3e-4,
        "vf_coef": 1.0,  # unused by the Spinning Up update: actor and critic step apart
        "ent_coef": 0.0,
        "max_grad_norm": 1e6,  # Spinning Up does not clip gradients
        "normalize_advantage": True,  # Spinning Up normalises advantages (over the batch)
        "log_std_init": choices.PPO_LOG_STD_INIT,
        "ortho_init": False,  # Spinning Up keeps PyTorch's default init
        "normalize_obs": False,  # the code scales neither observations nor rewards
        "reward_scale": 1.0,
        "effort_on": "clipped",
        "eval_every": 10,  # ours: deterministic errors in the learning curve every N updates
    },
    # Our tuned recipe: sub-cm at the 8 horizontal targets in the least wall time on 2 cores.
    # Measured on 2M-step runs (results/fast_preset/NOTES.md): gradient passes per sample
    # won most (5 -> 10 -> 20 epochs: 2.7 -> 1.0 -> 0.89 cm), smaller updates next (256 ->
    # 64 envs); lambda 0.9, gamma 1, log-std -1.6, 32 envs or rewards x 100 did worse, ReLU
    # the same as tanh. 3M steps at 10 epochs plateaued at 1.1 cm.
    "fast": {
        "total_steps": 2_000_000,
        "n_envs": 64,  # 6400 steps per update: more, smaller updates than the paper's 10 000
        "n_steps": 100,  # one whole episode per env per update
        "batch_size": 1600,  # 4 minibatches x 20 epochs = 80 gradient steps per update
        "update": "sb3",  # SB3's PPO update: actor and critic from one summed loss
        "n_epochs": 20,  # the update dominates wall time, but each sample is worth 20 passes
        "target_kl": None,  # no KL stop: it cut late updates short in the paper recipe
        "gamma": 0.99,
        "gae_lambda": 0.97,  # 0.9 learnt the target step (50 steps away) much slower
        "clip_range": 0.2,
        "learning_rate": 1e-3,
        "lr_final_fraction": 0.05,  # linear decay: the last sub-cm comes as the rate falls
        "vf_lr_scale": 1.0,
        "vf_coef": 0.5,
        "ent_coef": 0.0,
        "max_grad_norm": 0.5,
        "normalize_advantage": True,
        "log_std_init": -1.0,  # std 0.37 of full torque; -0.5 wastes effort, -1.6 explores too little
        "ortho_init": True,
        # Targets differ by only +-15 cm in the raw obs: fixed scaling (policy.ObsScaler)
        # lets the net tell them apart; rewards x 20 put the critic's targets near 1 (the
        # raw returns are ~0.05), which suits Adam's step sizes.
        "normalize_obs": True,
        "reward_scale": 20.0,
        "effort_on": "clipped",
        "eval_every": 10,
    },
}
# A tiny budget for tests and demos (~30 s on 2 cores): the fast recipe at half the epochs,
# cut short. No accuracy expected (about 5 cm).
PPO_PRESETS["smoke"] = {**PPO_PRESETS["fast"], "total_steps": 320_000, "n_epochs": 10}


def resolve(params: TrainParams) -> dict[str, Any]:
    """The preset's hyperparameters with ``params`` overrides applied (JSON-able)."""
    hp = dict(PPO_PRESETS[params.preset])
    if params.n_envs is not None:
        hp["n_envs"] = params.n_envs
        # Keep the preset's number of minibatches per update when the batch size changes.
        minibatches = max(1, PPO_PRESETS[params.preset]["n_envs"] * hp["n_steps"] // hp["batch_size"])
        hp["batch_size"] = max(1, hp["n_envs"] * hp["n_steps"] // minibatches)
    if params.total_steps is not None:
        hp["total_steps"] = params.total_steps
    hp["activation"] = params.activation
    hp["net_arch"] = {"pi": list(choices.PPO_HIDDEN), "vf": list(choices.PPO_HIDDEN)}
    return hp
