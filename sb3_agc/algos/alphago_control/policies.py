"""ResidualPolicy: an ActorCriticPolicy whose actor is the PID plus a learned residual (the human prior built in).

The actor's mean is ``pid(obs) + W h(obs) + b``, where ``pid`` is the official PID's action read off the observation's
PID terms (:mod:`sb3_agc.envs.features`), ``h`` the actor MLP's latent, and ``W, b`` start at zero: the untrained policy
plays exactly the PID, and training learns only the correction. The critic is the usual MLP value head.
"""

import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import MlpExtractor
from stable_baselines3.common.type_aliases import Schedule

from sb3_agc.controllers.pid import OFFICIAL_GAINS
from sb3_agc.envs.features import INTEGRAL_SCALE, OBS_SIZE

ERROR, INTEGRAL, PREV_ERROR = OBS_SIZE - 3, OBS_SIZE - 2, OBS_SIZE - 1


def pid_action(obs: th.Tensor) -> th.Tensor:
    """The official PID's action ``[n, 1]`` from observations ``[n, OBS_SIZE]``."""
    p, i, d = OFFICIAL_GAINS
    error = obs[:, ERROR]
    return (p * error + i * obs[:, INTEGRAL] / INTEGRAL_SCALE + d * (error - obs[:, PREV_ERROR]))[:, None]


class PIDLatent(MlpExtractor):
    """The actor's latent is the MLP's output with the PID's action appended as a last column."""

    def __init__(self, feature_dim: int, *args, **kwargs):
        super().__init__(feature_dim, *args, **kwargs)
        self.latent_dim_pi += 1

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        return th.cat([self.policy_net(features), pid_action(features)], dim=1)


class ResidualHead(th.nn.Module):
    """Mean action = the latent's last column (the PID) + a zero-initialised linear map of the rest."""

    def __init__(self, latent_dim: int, action_dim: int):
        super().__init__()
        self.linear = th.nn.Linear(latent_dim, action_dim)
        th.nn.init.zeros_(self.linear.weight)
        th.nn.init.zeros_(self.linear.bias)

    def forward(self, latent: th.Tensor) -> th.Tensor:
        return self.linear(latent[:, :-1]) + latent[:, -1:]


class ResidualPolicy(ActorCriticPolicy):
    """ActorCriticPolicy on raw TinyPhysics observations whose untrained actor plays the PID exactly."""

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = PIDLatent(self.features_dim, self.net_arch, self.activation_fn, self.device)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        self.action_net = ResidualHead(self.mlp_extractor.latent_dim_pi - 1, self.action_space.shape[0]).to(self.device)
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)
