"""Reinforcement-learning interfaces: the arena as a Gymnasium environment
(:mod:`cnnav.rl.env`) and the deep-RL baseline trained on it (:mod:`cnnav.rl.baseline`).

Both need the optional extra ``pip install 'cnnav[rl]'`` (gymnasium, stable-baselines3 and a
CPU torch). Importing this package imports Gymnasium if it is installed (not torch, not
Stable-Baselines3) and registers the environment's id with a string entry point
(:func:`register_envs`), so ``gymnasium.make("cnnav/NavArena-v0")`` builds it on demand.
"""

from __future__ import annotations

ENV_ID = "cnnav/NavArena-v0"
RL_EXTRA_HINT = "pip install 'cnnav[rl]'"


def register_envs() -> None:
    """Register ``cnnav/NavArena-v0`` with Gymnasium (idempotent). The entry point of the
    package's ``gymnasium.envs`` group, and what importing :mod:`cnnav.rl` does when Gymnasium
    is installed."""
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="cnnav.rl.env:NavArenaEnv")


def rl_available() -> bool:
    """Whether the ``rl`` extra's packages can be imported (without importing them)."""
    from importlib.util import find_spec

    return all(find_spec(m) is not None for m in ("gymnasium", "stable_baselines3", "torch"))


try:  # `gymnasium.make("cnnav.rl:cnnav/NavArena-v0")` imports this module, then finds the id
    import gymnasium as _gymnasium  # noqa: F401
except ImportError:  # the rl extra is not installed: nothing to register
    pass
else:
    register_envs()
