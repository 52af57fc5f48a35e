"""Batched continuous MCTS with progressive widening and PUCT, guided by the PID prior (the paper's sections 4.2-4.3).

Every root (segment) has its own tree; all roots search in lockstep. A wave sends ``wave`` simulations per root down
the trees at once: the chosen rows are branched off the real simulator and stepped together, so each model call
carries ``roots * wave`` rows. Rewards are the per-step shares of the official cost, so Q is in (minus) cost units.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sb3_agc.envs.task import ControlTask
from sb3_agc.errors import AGCError
from sb3_agc.search.config import SearchConfig
from sb3_agc.search.tree import Trees
from sb3_agc.sim.constants import STEER_RANGE
from sb3_agc.sim.twin import twin_of

PolicyFn = Callable[[np.ndarray], np.ndarray]  # observations [rows, 304] -> mean actions [rows]
ValueFn = Callable[[np.ndarray], np.ndarray]  # observations [rows, 304] -> values [rows], in return units


@dataclass
class SearchResult:
    """What a search found at each root, the learners' targets.

    :param actions: the root's children actions ``[roots, M]`` (nan where not expanded)
    :param visits: their visit counts
    :param q: their mean discounted returns (minus cost; nan where unvisited)
    :param target: softmax(Q / tau) over the visited children, 0 elsewhere
    :param action: the action to play at each root
    :param value: each root's value, the mean return of its simulations
    :param model_rows: model rows the search evaluated
    """

    actions: np.ndarray
    visits: np.ndarray
    q: np.ndarray
    target: np.ndarray
    action: np.ndarray
    value: np.ndarray
    model_rows: int


def quadratic_peak(actions: np.ndarray, q: np.ndarray, visits: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Per root, the maximiser of a visit-weighted least-squares quadratic through (action, Q), within the sampled
    actions' range; ``fallback`` where the fit is concave-up or ill-posed (fewer than three distinct actions)."""
    seen = visits > 0
    x = np.where(seen, actions - fallback[:, None], 0.0)
    y = np.where(seen, np.nan_to_num(q), 0.0)
    w = visits.astype(np.float64)
    moments = [np.sum(w * x**k, axis=1) for k in range(5)]
    rhs = [np.sum(w * y * x**k, axis=1) for k in range(3)]
    a = np.stack([np.stack([moments[i + j] for j in range(3)], axis=-1) for i in range(3)], axis=-2)
    b = np.stack(rhs, axis=-1)
    ok = (np.abs(np.linalg.det(a)) > 1e-18) & (np.sum(seen, axis=1) >= 3)
    coef = np.zeros_like(b)
    coef[ok] = np.linalg.solve(a[ok], b[ok][..., None])[..., 0]
    concave = ok & (coef[:, 2] < 0)
    peak = np.where(concave, -coef[:, 1] / np.where(concave, 2 * coef[:, 2], 1.0), 0.0)
    lo = np.where(seen, x, np.inf).min(axis=1)
    hi = np.where(seen, x, -np.inf).max(axis=1)
    return fallback + np.where(concave, np.clip(peak, lo, hi), 0.0)


class GuidedMCTS:
    """The search; :class:`~sb3_agc.search.config.SearchConfig` says which variant.

    :param config: the settings
    :param policy: a policy's mean action, for ``prior="policy"`` or ``rollout="policy"``
    :param value: a value estimate, for ``rollout="value"``
    """

    def __init__(self, config: SearchConfig, policy: PolicyFn | None = None, value: ValueFn | None = None):
        if policy is None and "policy" in (config.prior, config.rollout):
            raise AGCError("this search needs a policy (a trained model) for its prior or rollouts")
        if value is None and config.rollout == "value":
            raise AGCError("this search needs a value function (a trained model) for its leaves")
        self.config = config
        self.policy = policy
        self.value = value
        self.rng = np.random.default_rng(config.seed)
        self.previous: np.ndarray | None = None  # per root, the last chosen offset from the prior (warm_start)

    def _policy_action(self, kind: str, task: ControlTask) -> np.ndarray:
        if kind == "pid":
            return task.expert_action()
        if kind == "policy":
            return np.asarray(self.policy(task.observe()), dtype=np.float64).reshape(len(task))
        return self.rng.uniform(*STEER_RANGE, size=len(task))

    def _proposals(self, task: ControlTask) -> np.ndarray:
        """A fresh action proposal for every row below the root: N(prior, sigma^2), or uniform."""
        if self.config.prior == "uniform":
            return self.rng.uniform(*STEER_RANGE, size=len(task))
        mean = self._policy_action(self.config.prior, task)
        return np.clip(mean + self.config.sigma * self.rng.standard_normal(len(task)), *STEER_RANGE)

    def _below_root_action(self, task: ControlTask) -> np.ndarray:
        kind = self.config.rollout if self.config.rollout != "value" else self.config.prior
        return self._policy_action(kind, task)

    def search(self, task: ControlTask) -> SearchResult:
        """Search from each row of ``task`` (left unchanged) and return the root statistics."""
        cfg = self.config
        roots = len(task)
        tree_levels = 1 if cfg.guided_tree else cfg.depth
        levels = cfg.depth + (0 if cfg.rollout == "value" else cfg.horizon)
        trees = Trees(roots, 1 + cfg.simulations * tree_levels, cfg.max_children)
        if cfg.dirichlet_fraction > 0:
            eta = self.rng.dirichlet(np.full(cfg.max_children, cfg.dirichlet_alpha), size=roots)
            trees.weight = (1 - cfg.dirichlet_fraction) + cfg.dirichlet_fraction * cfg.max_children * eta
        noise = self.rng.random((roots, cfg.simulations * cfg.samples, levels)) if cfg.common_noise else None
        rows_before = task.sim.model.rows  # a twin's rows count into the task's model too
        prior = None if cfg.prior == "uniform" else np.clip(self._policy_action(cfg.prior, task), *STEER_RANGE)
        if cfg.warm_start and (self.previous is None or len(self.previous) != roots):
            self.previous = np.zeros(roots)
        centre = None if prior is None else np.clip(prior + self.previous, *STEER_RANGE) if cfg.warm_start else prior
        for start in range(0, cfg.simulations, cfg.wave):
            self._wave(task, trees, min(cfg.wave, cfg.simulations - start), tree_levels, levels, noise, prior, centre)
        result = self._result(trees, task.sim.model.rows - rows_before)
        if cfg.warm_start and prior is not None:
            self.previous = result.action - prior
        return result

    def _root_offers(self, trees: Trees, prior: np.ndarray | None, centre: np.ndarray | None) -> np.ndarray:
        """The action each root would add if it widens now: the prior's own action first (``include_prior``), then
        the previous plan (``warm_start``), then N(centre, sigma^2) draws (uniform without a prior)."""
        cfg = self.config
        if prior is None:
            return self.rng.uniform(*STEER_RANGE, size=trees.n)
        around, sigma = centre, cfg.sigma
        if cfg.refine and (trees.visits[:, 0] > 0).all():  # a wave has been backed up: draw around the best child
            ids, visits, q = trees.child_stats(np.zeros(trees.n, dtype=np.int64))
            best = ids[trees.trees, np.argmax(np.where(visits > 0, q, -np.inf), axis=1)]
            around, sigma = trees.action[trees.trees, best], sigma / 2
        offer = np.clip(around + sigma * self.rng.standard_normal(trees.n), *STEER_RANGE)
        fixed = [prior] if cfg.include_prior else []
        if cfg.warm_start:
            fixed.append(centre)
        count = trees.n_children[:, 0]
        for k, action in reversed(list(enumerate(fixed))):
            offer = np.where(count == k, action, offer)
        return offer

    def _wave(self, task, trees: Trees, width: int, tree_levels: int, levels: int, noise, prior, centre) -> None:
        """``width`` simulations per root, each of ``samples`` rollouts, stepped together level by level."""
        cfg = self.config
        roots = len(task)
        sims = np.repeat(np.arange(roots), width)  # the tree of each simulation
        tree_of = np.repeat(sims, cfg.samples)  # the tree of each row
        first = np.arange(0, len(tree_of), cfg.samples)  # the first row of each simulation
        model = twin_of(task.sim.model, cfg.device) if cfg.backend == "torch" else None
        branch = task.branch(tree_of, self.rng, cfg.transitions == "expected", model)
        node = np.zeros(len(sims), dtype=np.int64)
        ordinal = np.zeros(len(sims), dtype=np.int64)
        offset = np.zeros(len(tree_of))
        path, rewards = [], []
        for level in range(levels):
            if branch.done:
                break
            if level < tree_levels:
                proposals = None if level == 0 else self._proposals(branch)[first]
                for slot in range(width):
                    rows = np.arange(roots) * width + slot
                    offer = self._root_offers(trees, prior, centre) if level == 0 else proposals[rows]
                    node[rows] = trees.select(
                        node[rows], offer, cfg.widening_k, cfg.widening_alpha, cfg.exploration, root=level == 0
                    )
                    if level == 0:
                        ordinal[rows] = trees.visits[trees.trees, node[rows]] + trees.pending[trees.trees, node[rows]] - 1
                path.append(node.copy())
                actions = np.repeat(trees.action[sims, node], cfg.samples)
                if level == 0 and prior is not None:
                    offset = actions - prior[tree_of]
            else:
                actions = self._below_root_action(branch)
                if level < cfg.hold:
                    actions = actions + offset
            if noise is None:
                uniforms = None
            else:
                draw = np.minimum(ordinal, cfg.simulations - 1)[:, None] * cfg.samples + np.arange(cfg.samples)
                uniforms = noise[tree_of, draw.reshape(-1), level]
            reward = branch.step(actions, uniforms)
            rewards.append(-branch.sim.expected_step_cost(branch.sim.t - 1) if cfg.expected_cost else reward)
        ret = np.zeros(len(tree_of))
        if cfg.rollout == "value" and not branch.done:
            ret = np.asarray(self.value(branch.observe()), dtype=np.float64).reshape(len(tree_of))
        returns = []
        for reward in reversed(rewards):
            ret = reward + cfg.gamma * ret
            returns.append(ret.reshape(len(sims), cfg.samples).mean(axis=1))
        returns.reverse()
        trees.backup(sims, path, returns[: len(path)])

    def _result(self, trees: Trees, model_rows: int) -> SearchResult:
        cfg = self.config
        roots = np.zeros(trees.n, dtype=np.int64)
        ids, visits, q = trees.child_stats(roots)
        valid = ids >= 0
        actions = np.where(valid, trees.action[trees.trees[:, None], np.maximum(ids, 0)], np.nan)
        seen = visits > 0
        logits = np.where(seen, np.nan_to_num(q) / cfg.temperature, -np.inf)
        weights = np.exp(logits - logits.max(axis=1, keepdims=True))
        target = weights / weights.sum(axis=1, keepdims=True)
        best_q = np.argmax(np.where(seen, q, -np.inf), axis=1)
        if cfg.choose == "visits":
            order = np.lexsort((np.where(seen, q, -np.inf), visits), axis=1)  # most visits, then higher Q
            best = order[:, -1]
        else:
            best = best_q
        action = actions[trees.trees, best]
        if cfg.choose == "mean":  # written around the best action so equal actions give it exactly
            action = action + np.sum(np.where(seen, target * (actions - action[:, None]), 0.0), axis=1)
        elif cfg.choose == "fit":
            action = quadratic_peak(actions, q, visits, action)
        value = trees.value_sum[:, 0] / np.maximum(trees.visits[:, 0], 1)
        return SearchResult(actions, visits, q, target, action, value, model_rows)
