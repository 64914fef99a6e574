"""Gymnasium environments of the hoist: ``import hoist_mj.envs`` registers them.

==============================  ==================================================================
id                              what
==============================  ==================================================================
``hoist_mj/SemiActive-v0``      four MR-damper currents per 1 ms control tick, scored as the
                                controller benchmark scores a law (:class:`SemiActiveEnv`)
==============================  ==================================================================

``gymnasium.make("hoist_mj/SemiActive-v0", **kwargs)`` after ``import hoist_mj.envs``, or
``gymnasium.make("hoist_mj.envs:hoist_mj/SemiActive-v0")`` without it (Gymnasium imports the
module).  The entry point is a string, so registering imports neither MuJoCo nor the plant.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "hoist_mj/SemiActive-v0"

if ENV_ID not in gymnasium.registry:
    # No max_episode_steps: each scenario has its own length, and the env truncates at its end.
    gymnasium.register(id=ENV_ID, entry_point="hoist_mj.envs.semi_active:SemiActiveEnv")


def __getattr__(name: str):
    # Lazy, as the registration: importing the package does not build anything.
    if name in ("SemiActiveEnv", "OBSERVATION_FIELDS"):
        from hoist_mj.envs import semi_active

        return getattr(semi_active, name)
    if name in ("FaultDistribution", "EpisodeSource"):
        from hoist_mj.envs import episodes

        return getattr(episodes, name)
    raise AttributeError(f"module 'hoist_mj.envs' has no attribute {name!r}")


__all__ = ["ENV_ID", "EpisodeSource", "FaultDistribution", "OBSERVATION_FIELDS", "SemiActiveEnv"]
