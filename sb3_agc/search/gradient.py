"""Gradient refinement of a plan's steers through the torch twin (the search's ``gradient_steps``).

A root child's plan is scored on the expected-value plant as the search scores it (expected step costs plus the
smoothness and variance penalties, discounted); here the steers of every step are free, and L-BFGS moves them down
that score's exact gradient. The result goes back to the tree as a plan, offsets from the rollouts' closed loop (the
PID's or a policy's) along the path the refined steers take, so the tree scores it on its own branches like any
other child.
"""

from collections.abc import Callable

import numpy as np
import torch

from sb3_agc.envs.task import ControlTask
from sb3_agc.search.config import SearchConfig
from sb3_agc.sim.constants import STEER_RANGE
from sb3_agc.sim.twin import TorchPhysicsModel, expected_rollout, step_costs


def plan_score(
    model: TorchPhysicsModel,
    inputs: dict[str, torch.Tensor],
    steers: torch.Tensor,
    last: torch.Tensor,
    t: int,
    penalties: tuple[float, float, float],
    relaxation: str,
    backward: bool = False,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Each row's discounted cost of playing ``steers`` (clipped to the steer range) from step ``t``, and its path.

    :param model: the twin; the rollout's windows are counted on it (three rows each with ``backward``)
    :param inputs: :meth:`TorchPhysicsModel.rollout_inputs` of the rows
    :param steers: the steers of steps ``t .. t+H-1``, ``[b, H]``
    :param last: the steer of step ``t-1``, ``[b]``
    :param penalties: ``(smooth_cost, variance_cost, gamma)`` as the search's settings
    :param relaxation: how fed-back values enter the context (:data:`sb3_agc.sim.twin.RELAXATIONS`)
    :return: the costs ``[b]`` (minus the search's return) and the expected lateral accelerations ``[b, H]``
    """
    smooth_cost, variance_cost, gamma = penalties
    played = steers.clamp(*STEER_RANGE)
    rollout = expected_rollout(model.net, actions=played, relaxation=relaxation, **inputs)
    model.count(played.numel(), backward)
    costs = step_costs(rollout, t) + variance_cost * rollout.variance
    costs = costs + smooth_cost * torch.diff(torch.cat([last[:, None], played], dim=1), dim=1) ** 2
    discount = gamma ** torch.arange(played.shape[1], dtype=costs.dtype, device=costs.device)
    return (costs * discount).sum(dim=1), rollout.lataccel


def _direction(grad: torch.Tensor, pairs: list[tuple[torch.Tensor, torch.Tensor]], fallback: torch.Tensor) -> torch.Tensor:
    """Per row, minus the L-BFGS estimate of the inverse Hessian times ``grad`` (the two-loop recursion on the
    curvature pairs ``(s, y)``). A pair whose curvature ``s'y`` is not positive for a row is left out for that row;
    the initial inverse Hessian is ``s'y / y'y`` of the row's latest usable pair, ``fallback`` without one."""
    rhos = [torch.where(sy > 1e-12, 1 / sy.clamp_min(1e-12), 0.0) for sy in ((s * y).sum(dim=1) for s, y in pairs)]
    gamma = fallback
    for (s, y), rho in zip(pairs, rhos, strict=True):
        gamma = torch.where(rho > 0, (s * y).sum(dim=1) / (y * y).sum(dim=1).clamp_min(1e-12), gamma)
    q, alphas = grad, []
    for (s, y), rho in reversed(list(zip(pairs, rhos, strict=True))):
        alphas.append(rho * (s * q).sum(dim=1))
        q = q - alphas[-1][:, None] * y
    r = gamma[:, None] * q
    for (s, y), rho, alpha in zip(pairs, rhos, reversed(alphas), strict=True):
        r = r + s * (alpha - rho * (y * r).sum(dim=1))[:, None]
    return -r


def refine_steers(
    score: Callable[[torch.Tensor], tuple[torch.Tensor, torch.Tensor]],
    steers: np.ndarray,
    evaluations: int,
    device: torch.device,
) -> tuple[np.ndarray, torch.Tensor]:
    """``steers [b, H]`` moved by L-BFGS on ``score(steers) -> (costs [b], outcome [b, k])``, each row on its own (its
    own curvature pairs and backtracking line search, so that a row refines the same whatever rows it runs beside), in
    ``evaluations`` evaluations of ``score`` with its gradient: one at the start, then one trial point per row each.

    A row's trial is accepted where it lowers the cost by the Armijo condition, and gives the row its next
    direction; a rejected one shrinks the row's step to the minimum of the parabola through the cost, its slope and
    the trial's cost (between a tenth and half of the step). The first direction is minus the gradient times the
    Polyak step ``cost / |grad|^2`` (for a least cost of 0), and no steer moves by more than 0.1. Returns the refined
    steers, clipped to the steer range, and ``score``'s outcome there (from the evaluation that accepted them, so that
    no further pass is needed)."""

    def evaluate(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = x.detach().requires_grad_(True)
        cost, outcome = score(x)
        (grad,) = torch.autograd.grad(cost.sum(), x)
        return cost.detach(), grad, outcome.detach()

    x = torch.tensor(steers, dtype=torch.float32, device=device)
    cost, grad, outcome = evaluate(x)
    norm = (grad * grad).sum(dim=1).clamp_min(1e-12)
    scale = torch.minimum(0.1 / grad.abs().amax(dim=1).clamp_min(1e-6), cost.clamp_min(0) / norm)
    direction, step = -scale[:, None] * grad, torch.ones_like(cost)
    pairs: list[tuple[torch.Tensor, torch.Tensor]] = []
    for _ in range(evaluations - 1):
        trial = x + step[:, None] * direction
        trial_cost, trial_grad, trial_outcome = evaluate(trial)
        slope = (grad * direction).sum(dim=1)
        ok = trial_cost <= cost + 1e-4 * step * slope
        # a rejected step shrinks to the minimum of the parabola through the cost, its slope and the trial's cost
        rise = (trial_cost - cost - slope * step).clamp_min(1e-12)
        shrunk = (-slope * step**2 / (2 * rise)).clamp(0.1 * step, 0.5 * step)
        keep = ok[:, None].to(x.dtype)
        pairs.append(((trial - x) * keep, (trial_grad - grad) * keep))
        x, grad = torch.where(ok[:, None], trial, x), torch.where(ok[:, None], trial_grad, grad)
        cost = torch.where(ok, trial_cost, cost)
        outcome = torch.where(ok[:, None], trial_outcome, outcome)
        quasi = _direction(grad, pairs, scale)
        descent = (quasi * grad).sum(dim=1) < 0
        direction = torch.where(ok[:, None], torch.where(descent[:, None], quasi, -scale[:, None] * grad), direction)
        step = torch.where(ok, torch.ones_like(step), shrunk)
    return np.clip(x.double().cpu().numpy(), *STEER_RANGE), outcome


def closed_loop_offsets(
    start: ControlTask, steers: np.ndarray, path: np.ndarray, law: Callable[[ControlTask], np.ndarray], prior: np.ndarray
) -> np.ndarray:
    """The offsets from the closed loop of ``law`` that play ``steers`` along ``path`` from ``start``: at each step
    the steer minus the action ``law`` takes in the state the path has reached, and at the first step the steer minus
    ``prior`` (the clipped prior action a root child's first offset is added to), ``[b, H]``, the last one held past
    the segment's end. ``start`` is stepped along the path (:meth:`ControlTask.replay`, no model call), so that
    ``law`` sees what a rollout would show it.

    :param steers: the steers ``[b, H]``
    :param path: the lateral acceleration after each step ``[b, H]``
    :param law: the rollouts' action in a task's state (the PID's, or a policy's)
    """
    offsets = np.empty_like(steers)
    for k in range(steers.shape[1]):
        if start.done:  # past the segment's end, where no rollout steps, the last offset is held
            offsets[:, k:] = offsets[:, k - 1 : k]
            break
        offsets[:, k] = steers[:, k] - (prior if k == 0 else law(start))
        start.replay(steers[:, k], path[:, k])
    return offsets


def refined_plan(
    twin: TorchPhysicsModel,
    start: ControlTask,
    steers: np.ndarray,
    law: Callable[[ControlTask], np.ndarray],
    prior: np.ndarray,
    config: SearchConfig,
) -> np.ndarray:
    """``steers [b, H]`` refined from the state of ``start`` (an expected-value branch of the roots on ``twin``,
    stepped along the refined path by this call) in ``config.gradient_steps`` evaluations, as a root child's plan:
    offsets from the closed loop of ``law`` along the refined steers' path on the twin, ``[b, config.plan]`` (the last
    offset held where the plan outlasts the rollout).

    :param law: the rollouts' action in a task's state, whose closed loop a plan's offsets are added to
    :param prior: the roots' clipped prior actions, to which a child's first offset is added
    """
    sim = start.sim
    inputs = twin.rollout_inputs(sim, steers.shape[1])
    last = torch.as_tensor(sim.action[:, sim.t - 1], dtype=torch.float32, device=twin.device)
    relaxation = "nearest" if config.nearest_tokens else "blend"  # the branches' own feedback
    penalties = (config.smooth_cost, config.variance_cost, config.gamma)

    def score(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return plan_score(twin, inputs, x, last, sim.t, penalties, relaxation, backward=True)

    refined, path = refine_steers(score, steers, config.gradient_steps, twin.device)
    offsets = closed_loop_offsets(start, refined, path.double().cpu().numpy(), law, prior)
    # a plan longer than the rollout holds its last offset, as a plan's last offset is held to the rollout's end
    return np.pad(offsets[:, : config.plan], ((0, 0), (0, max(0, config.plan - offsets.shape[1]))), mode="edge")
