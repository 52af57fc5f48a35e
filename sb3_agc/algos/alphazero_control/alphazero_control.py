"""AlphaZeroControl: the same search and distillation from scratch, with no PID anywhere (standard A0C)."""

from typing import Any, ClassVar

from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy

from sb3_agc.algos.alphago_control.alphago_control import AlphaGoControl
from sb3_agc.algos.alphago_control.policies import ResidualPolicy


class AlphaZeroControl(AlphaGoControl):
    """:class:`AlphaGoControl` with the network as its only guide: proposals around the policy's mean at every tree
    level, value-network estimates at the leaves, no PID prior, no PID rollouts and no behaviour cloning.

    Takes the same arguments; ``rollout="random"`` swaps the value leaves for random rollouts.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": ActorCriticPolicy}  # no PID-residual actor

    def __init__(self, policy, env, prior: str = "policy", rollout: str = "value", guided_tree: bool = False, **kwargs: Any):
        residual = isinstance(policy, type) and issubclass(policy, ResidualPolicy)
        if prior == "pid" or rollout == "pid" or kwargs.get("bc_steps") or residual:
            raise ValueError("AlphaZeroControl uses no PID: use AlphaGoControl for PID priors, rollouts, cloning or actors")
        super().__init__(policy, env, prior=prior, rollout=rollout, guided_tree=guided_tree, **kwargs)
