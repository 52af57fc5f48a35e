"""AlphaZeroControl: the same search and distillation from scratch, with no PID anywhere (standard A0C)."""

from typing import Any

from sb3_agc.algos.alphago_control.alphago_control import AlphaGoControl


class AlphaZeroControl(AlphaGoControl):
    """:class:`AlphaGoControl` with the network as its only guide: proposals around the policy's mean at every tree
    level, value-network estimates at the leaves, no PID prior, no PID rollouts and no behaviour cloning.

    Takes the same arguments; ``rollout="random"`` swaps the value leaves for random rollouts.
    """

    def __init__(self, policy, env, prior: str = "policy", rollout: str = "value", guided_tree: bool = False, **kwargs: Any):
        if prior == "pid" or rollout == "pid" or kwargs.get("bc_steps"):
            raise ValueError("AlphaZeroControl uses no PID: use AlphaGoControl for a PID prior, PID rollouts or cloning")
        super().__init__(policy, env, prior=prior, rollout=rollout, guided_tree=guided_tree, **kwargs)
