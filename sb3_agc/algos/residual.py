"""The PID head start for SB3's baselines: PPO, SAC and TD3 actors that are the PID plus a zero-initialised residual.

PPO takes :class:`~sb3_agc.algos.alphago_control.policies.ResidualPolicy`, AlphaGoControl's own (a Gaussian whose mean
is the PID plus the residual, in steer units, with ``log_std_init`` setting its small initial spread). SAC and TD3
squash their actions into the action space with a tanh, so their residual sits before it: the pre-tanh mean is
``atanh(pid scaled to [-1, 1]) + W h(obs) + b`` with ``W, b`` zero, through the same
:class:`~sb3_agc.algos.alphago_control.policies.ResidualHead`, and the untrained actor plays the PID (to float32
rounding; a PID beyond the steer range plays its edge, as the simulator clips it). SAC's state-dependent log std
starts at ``log_std_init`` everywhere (zero weights). As for AlphaGoControl, the PID is read off the observation's
last three features, so the observations must reach the policy unnormalised.
"""

import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, SACPolicy
from stable_baselines3.sac.policies import Actor as SACActor
from stable_baselines3.td3.policies import Actor as TD3Actor
from stable_baselines3.td3.policies import TD3Policy

from sb3_agc.algos.alphago_control.policies import ResidualHead, ResidualPolicy, pid_action

EDGE = 1 - 1e-6  # atanh's argument stays inside (-1, 1): a PID at or past the steer range plays just inside its edge


def scaled_pid(obs: th.Tensor, low: th.Tensor, high: th.Tensor) -> th.Tensor:
    """The PID's action read off observations ``[n, OBS_SIZE]``, scaled from the steer's box ``[low, high]`` to
    [-1, 1], the squashed actors' action space: ``[n, 1]``, not clipped."""
    return 2 * (pid_action(obs) - low) / (high - low) - 1


class SquashedResidual(th.nn.Module):
    """Pre-tanh mean = atanh(the PID's action scaled to [-1, 1]) + a zero-initialised linear map of the latent.

    :param latent_dim: size of the actor's latent
    :param action_space: the steer's Box, whose bounds the scaling uses
    """

    def __init__(self, latent_dim: int, action_space: spaces.Box):
        super().__init__()
        self.head = ResidualHead(latent_dim, action_space.shape[0])
        self.register_buffer("low", th.as_tensor(action_space.low, dtype=th.float32))
        self.register_buffer("high", th.as_tensor(action_space.high, dtype=th.float32))

    def forward(self, latent: th.Tensor, features: th.Tensor) -> th.Tensor:
        scaled = scaled_pid(features, self.low, self.high)
        return self.head(th.cat([latent, th.atanh(scaled.clamp(-EDGE, EDGE))], dim=1))


class ResidualSACActor(SACActor):
    """SAC's actor with the PID inside its squashed Gaussian's mean (see the module's docstring)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.use_sde:
            raise ValueError("the residual SAC actor does not take use_sde")
        self.mu = SquashedResidual(self.mu.in_features, self.action_space)
        th.nn.init.zeros_(self.log_std.weight)
        th.nn.init.constant_(self.log_std.bias, self.log_std_init)

    def get_action_dist_params(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor, dict]:
        features = self.extract_features(obs, self.features_extractor)
        latent = self.latent_pi(features)
        return self.mu(latent, features), th.clamp(self.log_std(latent), LOG_STD_MIN, LOG_STD_MAX), {}


class ResidualTD3Actor(TD3Actor):
    """TD3's deterministic actor, ``tanh`` of the PID's pre-tanh action plus the residual."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.latent_pi = th.nn.Sequential(*create_mlp(self.features_dim, -1, self.net_arch, self.activation_fn))
        last = self.net_arch[-1] if self.net_arch else self.features_dim
        self.mu = SquashedResidual(last, self.action_space)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        features = self.extract_features(obs, self.features_extractor)
        return th.tanh(self.mu(self.latent_pi(features), features))


class ResidualSACPolicy(SACPolicy):
    """SACPolicy whose untrained actor plays the PID; ``log_std_init`` (default -3) is its initial log std."""

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> ResidualSACActor:
        return ResidualSACActor(**self._update_features_extractor(self.actor_kwargs, features_extractor)).to(self.device)


class ResidualTD3Policy(TD3Policy):
    """TD3Policy whose untrained actor (and its target) plays the PID."""

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> ResidualTD3Actor:
        return ResidualTD3Actor(**self._update_features_extractor(self.actor_kwargs, features_extractor)).to(self.device)


# What ``policy: ResidualPolicy`` names for each baseline.
RESIDUAL_POLICIES: dict[type[BaseAlgorithm], type[BasePolicy]] = {
    PPO: ResidualPolicy,
    SAC: ResidualSACPolicy,
    TD3: ResidualTD3Policy,
}
