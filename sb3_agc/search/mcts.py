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
from sb3_agc.search.gradient import refined_plan
from sb3_agc.search.tree import Trees
from sb3_agc.sim.batch import BatchSim, step_weights
from sb3_agc.sim.constants import CONTEXT_LENGTH, CONTROL_START_IDX, STEER_RANGE
from sb3_agc.sim.twin import twin_of
from sb3_agc.sim.warmup import refine, shipped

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
    :param plans: the root children's plans, offsets from the prior's closed-loop action ``[roots, M, max(plan, 1)]``
        (the last one held to the rollout's end; with ``plan=0`` the single offset held ``hold`` steps)
    """

    actions: np.ndarray
    visits: np.ndarray
    q: np.ndarray
    target: np.ndarray
    action: np.ndarray
    value: np.ndarray
    model_rows: int
    plans: np.ndarray | None = None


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


def gauss_newton_step(
    coords: np.ndarray, residuals: np.ndarray, seen: np.ndarray, ref: np.ndarray, damping: float
) -> np.ndarray:
    """Per root, the damped Gauss-Newton step from its reference child on a linear model of the children's residuals.

    The model ``r(c) = r_ref + G c`` is fitted by least squares to the seen children's residual differences; the step
    minimises ``|r_ref + G theta|^2`` with Levenberg-Marquardt damping ``damping * diag(G'G)``.

    :param coords: each child's coordinates relative to the reference child, ``[roots, M, K]``
    :param residuals: each child's residual vector, ``[roots, M, R]``
    :param seen: which children have been simulated, ``[roots, M]``
    :param ref: the reference child of each root, ``[roots]``
    :param damping: the relative damping
    :return: the steps ``[roots, K]`` (zero where fewer than K + 1 children were seen)
    """
    rows = np.arange(len(coords))
    r_ref = residuals[rows, ref]
    w = seen[..., None].astype(np.float64)
    c, dr = coords * w, (residuals - r_ref[:, None]) * w
    k = coords.shape[2]
    ridge = 1e-9 * (1 + np.einsum("rmk,rmk->r", c, c))[:, None, None] * np.eye(k)
    g = np.linalg.solve(c.transpose(0, 2, 1) @ c + ridge, c.transpose(0, 2, 1) @ dr).transpose(0, 2, 1)  # [roots, R, K]
    gtg = g.transpose(0, 2, 1) @ g
    curvature = np.einsum("rkk->rk", gtg)
    lhs = gtg + damping * curvature[:, :, None] * np.eye(k) + 1e-12 * (1 + curvature.max(1))[:, None, None] * np.eye(k)
    step = -np.linalg.solve(lhs, np.einsum("rjk,rj->rk", g, r_ref)[..., None])[..., 0]
    return np.where((seen.sum(axis=1) > k)[:, None], step, 0.0)


class GuidedMCTS:
    """The search; :class:`~sb3_agc.search.config.SearchConfig` says which variant.

    :param config: the settings
    :param policy: a policy's mean action, for ``prior="policy"`` or ``rollout="policy"``
    :param value: a value estimate, for ``rollout="value"`` or ``leaf_value``
    """

    def __init__(self, config: SearchConfig, policy: PolicyFn | None = None, value: ValueFn | None = None):
        if policy is None and "policy" in (config.prior, config.rollout):
            raise AGCError("this search needs a policy (a trained model) for its prior or rollouts")
        if value is None and (config.rollout == "value" or config.leaf_value):
            raise AGCError("this search needs a value function (a trained model) for its leaves")
        self.config = config
        self.policy = policy
        self.value = value
        self.rng = np.random.default_rng(config.seed)
        self.roots = 1  # the roots of the search in progress
        self.previous: np.ndarray | None = None  # per root, the last played plan shifted by a step (warm_start)
        self.plans = np.zeros((0, 0, 1))  # per root and node, the offsets from the prior that the node plays
        self.residuals = np.zeros((0, 0, 0))  # per root and node, a root child's residuals (``gauss_newton``)
        self.steers = np.zeros((0, 0, 0))  # per root and node, the steers a root child's rollout played (``gradient_steps``)
        self.estimator = shipped() if config.warmup_steers else None
        self.warmup: np.ndarray | None = None  # per root and draw, the warm-up steers its branches hold (``warmup_steers``)
        self.draw_weights = np.ones(1)  # the draws' weights in a simulation's return (``warmup_draws``)
        self.elites: np.ndarray | None = None  # per root, the last search's best plans shifted by a step (``carry``)

    def _draw(self, method: str, shape: tuple[int, ...], *args) -> np.ndarray:
        """Random draws of ``shape`` whose first axis holds the roots' rows in equal, root-major blocks: one block is
        drawn and every root gets it, so that a root's search does not depend on the other roots it runs beside (the
        planner scores the same batched as alone, in a challenge controller file)."""
        block = getattr(self.rng, method)(*args, size=(shape[0] // self.roots, *shape[1:]))
        return np.tile(block, (self.roots,) + (1,) * (block.ndim - 1))

    def _policy_action(self, kind: str, task: ControlTask) -> np.ndarray:
        if kind == "pid":
            return task.expert_action()
        if kind == "policy":
            return np.asarray(self.policy(task.observe()), dtype=np.float64).reshape(len(task))
        return self._draw("uniform", (len(task),), *STEER_RANGE)

    def _proposals(self, task: ControlTask) -> np.ndarray:
        """A fresh action proposal for every row below the root: N(prior, sigma^2), or uniform."""
        if self.config.prior == "uniform":
            return self._draw("uniform", (len(task),), *STEER_RANGE)
        mean = self._policy_action(self.config.prior, task)
        return np.clip(mean + self.config.sigma * self._draw("standard_normal", (len(task),)), *STEER_RANGE)

    def _below_root_action(self, task: ControlTask) -> np.ndarray:
        kind = self.config.rollout if self.config.rollout != "value" else self.config.prior
        return self._policy_action(kind, task)

    def search(self, task: ControlTask) -> SearchResult:
        """Search from each row of ``task`` (left unchanged) and return the root statistics."""
        cfg = self.config
        roots = self.roots = len(task)
        tree_levels = 1 if cfg.guided_tree else cfg.depth
        levels = cfg.depth + (0 if cfg.rollout == "value" else cfg.horizon)
        trees = Trees(roots, 1 + cfg.simulations * tree_levels, cfg.max_children)
        if cfg.dirichlet_fraction > 0:
            eta = self._draw("dirichlet", (roots,), np.full(cfg.max_children, cfg.dirichlet_alpha))
            trees.weight = (1 - cfg.dirichlet_fraction) + cfg.dirichlet_fraction * cfg.max_children * eta
        noise = self._draw("random", (roots, cfg.simulations * cfg.samples, levels)) if cfg.common_noise else None
        rows_before = task.sim.model.rows  # a twin's rows count into the task's model too
        in_context = task.sim.t < CONTROL_START_IDX + CONTEXT_LENGTH  # the warm-up's steers are still in the context
        self.warmup = self.estimator(task.sim.data, task.sim.seg) if self.estimator and in_context else None
        self.draw_weights = np.ones(1)
        if self.warmup is not None and cfg.warmup_offset:
            self.warmup, self.draw_weights = refine(task.sim, self.warmup, cfg.warmup_draws)
        elif self.warmup is not None:
            self.warmup = self.warmup[:, None]
        prior = None if cfg.prior == "uniform" else np.clip(self._policy_action(cfg.prior, task), *STEER_RANGE)
        length = max(cfg.plan, 1)
        if cfg.warm_start and (self.previous is None or self.previous.shape != (roots, length)):
            self.previous = np.zeros((roots, length))
            if cfg.handover and task.sim.t == CONTROL_START_IDX:  # its settings imply a prior and warm-up estimates
                held = self.warmup[:, len(self.draw_weights) // 2, -1]  # the estimate of the steer of step t - 1
                self.previous[:] = (held - prior)[:, None]
        centre = self.previous if cfg.warm_start else np.zeros((roots, length))
        self.plans = np.zeros((*trees.action.shape, length))  # each node's offsets from the prior
        self.residuals = np.zeros((*trees.action.shape, 4 * levels if cfg.gauss_newton else 0))
        self.steers = np.zeros((*trees.action.shape, levels if cfg.gradient_steps else 0))
        sigma = cfg.sigma
        fixed = ([np.zeros_like(centre)] if cfg.include_prior else []) + ([centre] if cfg.warm_start else [])
        if cfg.carry and self.elites is not None and self.elites.shape[::2] == (roots, length):  # these roots' plans
            fixed += list(self.elites.transpose(1, 0, 2))
        for wave, start in enumerate(range(0, cfg.simulations, cfg.wave), 1):
            width = min(cfg.wave, cfg.simulations - start)
            self._wave(task, trees, width, tree_levels, levels, noise, prior, centre, sigma, fixed)
            fixed = fixed[width:]  # those a narrow wave had no slot for come first in the next
            if cfg.gradient_steps and wave == cfg.gradient_wave and start + width < cfg.simulations:
                fixed.insert(0, self._gradient_plan(task, trees, prior))
            if cfg.gauss_newton and start + width < cfg.simulations:  # plans for the next wave
                centre = self._newton_plan(trees, sigma)
                fixed += [centre, (centre + self.plans[trees.trees, self._best(trees)]) / 2]
            elif cfg.recentre:
                centre = self._mean_plan(trees)
            if cfg.recentre:
                sigma *= cfg.sigma_decay
        result = self._result(trees, task.sim.model.rows - rows_before)
        if cfg.warm_start and prior is not None:
            if cfg.plan:  # the played plan, shifted by one step (its last offset held)
                played = self._mean_plan(trees) if cfg.choose == "mean" else self.plans[trees.trees, self._best(trees)]
                self.previous = np.concatenate([played[:, 1:], played[:, -1:]], axis=1)
                if cfg.carry:  # the best children by Q, shifted alike, are offered again next step
                    best = self.plans[trees.trees[:, None], np.maximum(self._ranked(trees, cfg.carry), 0)]
                    self.elites = np.concatenate([best[:, :, 1:], best[:, :, -1:]], axis=2)
            else:
                self.previous = (result.action - prior)[:, None]
        return result

    def _weights(self, trees: Trees) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The root children's ids, visits, Q and softmax(Q / tau) weights (0 where unvisited)."""
        ids, visits, q = trees.child_stats(np.zeros(trees.n, dtype=np.int64))
        seen = visits > 0
        logits = np.where(seen, np.nan_to_num(q) / self.config.temperature, -np.inf)
        weights = np.exp(logits - logits.max(axis=1, keepdims=True))
        return ids, visits, q, weights / weights.sum(axis=1, keepdims=True)

    def _ranked(self, trees: Trees, n: int) -> np.ndarray:
        """The node ids of each root's ``n`` highest-Q children, best first (ties in child order), ``[roots, n]``."""
        ids, visits, q = trees.child_stats(np.zeros(trees.n, dtype=np.int64))
        order = np.argsort(-np.where(visits > 0, q, -np.inf), axis=1, kind="stable")[:, :n]
        return np.take_along_axis(ids, order, axis=1)

    def _best(self, trees: Trees) -> np.ndarray:
        """The node id of each root's highest-Q child."""
        return self._ranked(trees, 1)[:, 0]

    def _mean_plan(self, trees: Trees) -> np.ndarray:
        """The softmax(Q / tau)-weighted mean of the root children's plans, ``[roots, plan]``."""
        ids, _, _, weights = self._weights(trees)
        return np.einsum("rm,rml->rl", weights, self.plans[trees.trees[:, None], np.maximum(ids, 0)])

    def _basis(self) -> np.ndarray:
        """The hat functions at ``knots`` evenly spaced steps of a plan, ``[knots, plan]``."""
        cfg = self.config
        knots = min(cfg.knots, cfg.plan)
        at = np.linspace(0, cfg.plan - 1, knots) if knots > 1 else np.zeros(1)
        return np.stack([np.interp(np.arange(cfg.plan), at, np.eye(knots)[k]) for k in range(knots)])

    def _perturbation(self, n: int) -> np.ndarray:
        """Standard normal draws at ``knots`` evenly spaced steps of a plan, linearly interpolated, ``[n, plan]``."""
        basis = self._basis()
        return self._draw("standard_normal", (n, len(basis))) @ basis

    def _newton_plan(self, trees: Trees, sigma: float) -> np.ndarray:
        """Each root's best child's plan moved by a damped Gauss-Newton step (see :func:`gauss_newton_step`) in knot
        coordinates, the step kept within ``2 sigma`` per knot, ``[roots, plan]``."""
        ids, visits, q = trees.child_stats(np.zeros(trees.n, dtype=np.int64))
        seen = visits > 0
        ref = np.argmax(np.where(seen, q, -np.inf), axis=1)
        safe = np.maximum(ids, 0)
        plans = self.plans[trees.trees[:, None], safe]
        basis = self._basis()
        base = plans[trees.trees, ref]
        coords = (plans - base[:, None]) @ np.linalg.pinv(basis)  # least-squares knot coordinates
        step = gauss_newton_step(coords, self.residuals[trees.trees[:, None], safe], seen, ref, self.config.damping)
        return base + np.clip(step, -2 * sigma, 2 * sigma) @ basis

    def _gradient_plan(self, task: ControlTask, trees: Trees, prior: np.ndarray) -> np.ndarray:
        """Each root's best child's steers refined on the twin (``gradient_steps``), as a plan ``[roots, plan]``."""
        cfg = self.config
        twin = twin_of(task.sim.model, cfg.device)
        warmup = None if self.warmup is None else self.warmup[:, len(self.draw_weights) // 2]  # the middle draw's
        start = task.branch(np.arange(len(task)), self.rng.spawn(1)[0], True, twin, cfg.nearest_tokens, warmup)
        return refined_plan(twin, start, self.steers[trees.trees, self._best(trees)], self._below_root_action, prior, cfg)

    def _root_offers(
        self, trees: Trees, prior: np.ndarray | None, centre: np.ndarray, sigma: float, fixed: list[np.ndarray], count
    ) -> tuple[np.ndarray, np.ndarray]:
        """The action and the plan (offsets from the prior, ``[roots, plan]``) each root would add if it widens now:
        the ``fixed`` plans first (the ``count``-th of them, counted per root from the wave's start: the prior's own
        action and the previous plan in the first wave, the Gauss-Newton plans later), then draws around ``centre``
        (uniform actions without a prior)."""
        cfg = self.config
        if prior is None:
            return self._draw("uniform", (trees.n,), *STEER_RANGE), centre
        refine = cfg.refine and (trees.visits[:, 0] > 0).all()  # a wave has been backed up: draw around the best child
        best = self._best(trees) if refine else None
        if cfg.plan:
            around = self.plans[trees.trees, best] if refine else centre
            plan = around + (sigma / 2 if refine else sigma) * self._perturbation(trees.n)
            for k, offsets in reversed(list(enumerate(fixed))):
                plan = np.where((count == k)[:, None], offsets, plan)
            return np.clip(prior + plan[:, 0], *STEER_RANGE), plan
        # one held offset: drawn around the clipped centre action, as the paper's form always was
        around = trees.action[trees.trees, best] if refine else np.clip(prior + centre[:, 0], *STEER_RANGE)
        offer = np.clip(around + (sigma / 2 if refine else sigma) * self._draw("standard_normal", (trees.n,)), *STEER_RANGE)
        for k, offsets in reversed(list(enumerate(fixed))):
            offer = np.where(count == k, np.clip(prior + offsets[:, 0], *STEER_RANGE), offer)
        return offer, (offer - prior)[:, None]

    def _wave(self, task, trees: Trees, width: int, tree_levels: int, levels: int, noise, prior, centre, sigma, fixed) -> None:
        """``width`` simulations per root, each of ``samples`` rollouts, stepped together level by level."""
        cfg = self.config
        roots = len(task)
        start = trees.n_children[:, 0].copy()
        draws = len(self.draw_weights)
        per = draws * cfg.samples  # a simulation's rows: its samples under each draw of the warm-up steers
        sims = np.repeat(np.arange(roots), width)  # the tree of each simulation
        tree_of = np.repeat(sims, per)  # the tree of each row
        first = np.arange(0, len(tree_of), per) + draws // 2 * cfg.samples  # each simulation's first row of its middle draw
        model = twin_of(task.sim.model, cfg.device) if cfg.backend == "torch" else None
        draw_of = np.tile(np.repeat(np.arange(draws), cfg.samples), len(sims))
        warmup = None if self.warmup is None else self.warmup[tree_of, draw_of]
        branch = task.branch(tree_of, self.rng.spawn(1)[0], cfg.transitions == "expected", model, cfg.nearest_tokens, warmup)
        node = np.zeros(len(sims), dtype=np.int64)
        ordinal = np.zeros(len(sims), dtype=np.int64)
        offsets = np.zeros((len(tree_of), 1))
        span = levels if cfg.plan else cfg.hold  # a plan's last offset holds to the rollout's end, an offset ``hold`` steps
        path, rewards, variances = [], [], []
        for level in range(levels):
            if branch.done:
                break
            if level < tree_levels:
                proposals = None if level == 0 else self._proposals(branch)[first]
                for slot in range(width):
                    rows = np.arange(roots) * width + slot
                    if level == 0:
                        count = trees.n_children[:, 0] - start
                        offer, plan = self._root_offers(trees, prior, centre, sigma, fixed, count)
                    else:
                        offer, plan = proposals[rows], None
                    size = trees.size.copy()
                    node[rows] = trees.select(
                        node[rows], offer, cfg.widening_k, cfg.widening_alpha, cfg.exploration, root=level == 0
                    )
                    if level == 0:
                        grown = np.flatnonzero(trees.size > size)
                        self.plans[grown, node[rows][grown]] = plan[grown]
                        ordinal[rows] = trees.visits[trees.trees, node[rows]] + trees.pending[trees.trees, node[rows]] - 1
                path.append(node.copy())
                actions = np.repeat(trees.action[sims, node], per)
                if level == 0 and prior is not None:
                    offsets = np.repeat(self.plans[sims, node], per, axis=0)
            else:
                actions = self._below_root_action(branch)
                if level < span:
                    actions = actions + offsets[:, min(level, offsets.shape[1] - 1)]
            if noise is None:
                uniforms = None
            else:
                draw = np.minimum(ordinal, cfg.simulations - 1)[:, None] * cfg.samples + np.tile(np.arange(cfg.samples), draws)
                uniforms = noise[tree_of, draw.reshape(-1), level]
            reward = branch.step(actions, uniforms)
            sim = branch.sim
            if cfg.expected_cost:
                reward = -sim.expected_step_cost(sim.t - 1)
            if cfg.smooth_cost:
                reward = reward - cfg.smooth_cost * (sim.action[:, sim.t - 1] - sim.action[:, sim.t - 2]) ** 2
            if cfg.variance_cost or cfg.gauss_newton:
                variances.append(sim.step_variance())
                reward = reward - cfg.variance_cost * variances[-1]
            rewards.append(reward)
        ret = np.zeros(len(tree_of))
        if (cfg.rollout == "value" or cfg.leaf_value) and not branch.done:
            weight = cfg.leaf_value or 1.0
            ret = weight * np.asarray(self.value(branch.observe()), dtype=np.float64).reshape(len(tree_of))
        returns = []
        for reward in reversed(rewards):
            ret = reward + cfg.gamma * ret
            returns.append(ret.reshape(len(sims), draws, cfg.samples).mean(axis=2) @ self.draw_weights)
        returns.reverse()
        trees.backup(sims, path, returns[: len(path)])
        if cfg.gradient_steps:
            played = branch.sim.action[first, branch.sim.t - len(rewards) : branch.sim.t]
            self.steers[sims, path[0]] = np.pad(played, ((0, 0), (0, levels - len(rewards))), mode="edge")
        if cfg.gauss_newton:
            self.residuals[sims, path[0]] = self._step_residuals(branch.sim, len(rewards), levels, variances)[first]

    def _step_residuals(self, sim: BatchSim, steps: int, levels: int, variances: list[np.ndarray]) -> np.ndarray:
        """Each row's residuals over the ``steps`` steps it just simulated on expected values, ``[rows, 4 * levels]``
        (zero past ``steps``): per step, the square roots of its discounted lataccel, jerk, variance and smoothness
        terms, whose squares sum to minus the row's return."""
        cfg = self.config
        t0 = sim.t - steps
        at = np.arange(t0, sim.t)
        lataccel, jerk = step_weights(at)
        m, prev = sim.lataccel[:, t0 : sim.t], sim.lataccel[:, t0 - 1 : sim.t - 1]
        var = np.stack(variances, axis=1)
        target = sim.data.target[sim.seg[:, None], at[None]]
        terms = [
            np.sqrt(lataccel) * (target - m),
            np.sqrt(jerk) * (m - prev),
            np.sqrt((lataccel + jerk + cfg.variance_cost) * np.maximum(var, 0.0)),
            np.sqrt(cfg.smooth_cost) * np.diff(sim.action[:, t0 - 1 : sim.t], axis=1),
        ]
        out = np.zeros((len(m), 4, levels))
        out[:, :, :steps] = np.stack(terms, axis=1) * np.sqrt(cfg.gamma ** np.arange(steps))
        return out.reshape(len(m), -1)

    def _result(self, trees: Trees, model_rows: int) -> SearchResult:
        cfg = self.config
        ids, visits, q, target = self._weights(trees)
        valid = ids >= 0
        actions = np.where(valid, trees.action[trees.trees[:, None], np.maximum(ids, 0)], np.nan)
        seen = visits > 0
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
        plans = np.where(valid[..., None], self.plans[trees.trees[:, None], np.maximum(ids, 0)], np.nan)
        return SearchResult(actions, visits, q, target, action, value, model_rows, plans)
