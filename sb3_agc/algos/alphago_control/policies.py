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


def solve_head(policy: ActorCriticPolicy, obs: th.Tensor, actions: th.Tensor, target: th.Tensor, ridge: float) -> None:
    """Set the actor's last linear layer and its log std to the exact minimiser of the policy loss
    ``-sum_i target_i log N(actions_i | mean(obs), std^2)`` over the given states, with the actor's trunk held fixed.

    For a Gaussian head the loss's minimiser over the mean's last layer is the least-squares fit of the
    target-weighted root action ``sum_i target_i actions_i`` (the search's played action with ``choose=mean``), and
    the std's is the root actions' weighted spread around that fit. The fit is a ridge regression, ``ridge`` times the
    squared weights on standardised latents (0: plain least squares, the minimum-norm solution where that is not
    unique), solved in float64 and folded back into the layer, so that the policy stays a plain SB3 policy. With
    ``net_arch`` ``pi=[]`` the trunk is the identity and this is the whole actor.

    :param obs: observations ``[n, obs_size]``
    :param actions: root actions ``[n, M]``
    :param target: softmax(Q / tau) over them ``[n, M]`` (0 for unvisited actions)
    :param ridge: ridge penalty on standardised latents, in the units of the summed squared errors
    """
    with th.no_grad():
        latent = policy.mlp_extractor.forward_actor(policy.extract_features(obs, policy.pi_features_extractor))
        if isinstance(policy.action_net, ResidualHead):
            layer, inputs, base = policy.action_net.linear, latent[:, :-1], latent[:, -1]
        else:
            layer, inputs, base = policy.action_net, latent, th.zeros(len(latent), device=latent.device)
        if layer.out_features != 1:
            raise ValueError(f"solve_head fits a one-dimensional action, not {layer.out_features}")
        target = target / target.sum(dim=1, keepdim=True)
        x, goal = inputs.double(), ((target * actions).sum(dim=1) - base).double()
        centre, scale = x.mean(dim=0), x.std(dim=0) + 1e-6
        z = (x - centre) / scale
        normal = z.T @ z + ridge * th.eye(z.shape[1], dtype=z.dtype, device=z.device)
        weights = th.linalg.pinv(normal, hermitian=True) @ (z.T @ (goal - goal.mean()))  # minimum norm where singular
        layer.weight.copy_((weights / scale)[None].to(layer.weight.dtype))
        layer.bias.copy_((goal.mean() - (centre / scale) @ weights)[None].to(layer.bias.dtype))
        mean = policy.get_distribution(obs).distribution.mean  # [n, 1]
        spread = (target * (actions - mean) ** 2).sum(dim=1).mean()
        policy.log_std.fill_(0.5 * th.log(spread.clamp_min(1e-12)).item())
