"""Search settings and the named presets (the paper's variants are settings of one search)."""

import dataclasses
from dataclasses import dataclass

from sb3_agc.errors import AGCError

PRIORS = ("pid", "uniform", "policy")
ROLLOUTS = ("pid", "random", "policy", "value")
CHOICES = ("q", "visits", "mean", "fit")
TRANSITIONS = ("sample", "expected")
BACKENDS = ("onnx", "torch")
TYPES = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}
DEVICES = ("auto", "cpu", "cuda")


@dataclass(frozen=True)
class SearchConfig:
    """Settings of the batched continuous MCTS (defaults: the paper's Table 3).

    :param simulations: simulations per control step and root
    :param depth: tree levels below the root whose actions the tree holds (at least 1: the root's own actions)
    :param guided_tree: only the root widens; the levels below it play the rollout policy (the paper's guided rollouts)
    :param horizon: rollout steps after the tree's levels, played by ``rollout``
    :param hold: in a guided tree, the root action's offset from its prior's mean is kept for this many steps (the
        levels below the root play their policy plus that offset); 1 is the paper's one-step deviation
    :param prior: where new actions are sampled: ``pid`` (N(PID, sigma^2)), ``uniform`` over the steer range, or
        ``policy`` (N(policy mean, sigma^2); needs a policy function)
    :param rollout: the policy after the tree: ``pid``, ``random`` (uniform steer), ``policy``, or ``value`` (the
        value function's estimate at the leaf instead of a rollout)
    :param sigma: standard deviation of the Gaussian proposals (Table 3's action variance 0.1 is sigma^2)
    :param exploration: PUCT constant c
    :param widening_k: progressive widening factor k in m = floor(k * N^alpha)
    :param widening_alpha: progressive widening exponent alpha
    :param dirichlet_alpha: Dirichlet noise concentration on the root's priors
    :param dirichlet_fraction: weight of the Dirichlet noise (0 disables it)
    :param gamma: discount
    :param temperature: tau of the softmax(Q / tau) policy target
    :param samples: rollouts per simulation (the samples of one edge visit, averaged into one backed-up return)
    :param wave: simulations per root evaluated together in one batch of model calls
    :param common_noise: the j-th sample of the i-th visit of every root child draws the same token uniforms (common
        random numbers), so that children visited equally often are compared on the same noise
    :param include_prior: the first root child is the prior's mean action itself
    :param expected_cost: score each simulated step by its cost's expectation over the token distribution instead of
        the sampled token's cost (unbiased, lower variance; the history still follows the simulated value)
    :param transitions: how the search's simulated steps pick the next lateral acceleration: ``sample`` (a token
        drawn as the simulator does) or ``expected`` (the expectation of the clipped prediction, so that a return is a
        deterministic function of the actions and one rollout per child compares children without sampling noise)
    :param nearest_tokens: an expected-value branch feeds each expected value back into the model's history as its
        nearest token; false: as the official tokenizer's, the bin at or above the value (v1 to v3), half a bin
        high on average, which the model carries forward: such a path drifts above the sampled plant's mean, by about
        0.01 after 2 steps and 0.03 after 15, and the planner undershoots
    :param warmup_steers: the search's branches hold estimates of the logged warm-up steers, which the simulator plays
        but never shows (:mod:`sb3_agc.sim.warmup`: a regression on the shown lateral accelerations and states), in
        place of the controller's own discarded warm-up outputs; they fill the model's context for the first 19 control
        steps, where a context without them describes a car that was not steering
    :param warmup_offset: with ``warmup_steers``, the estimates are shifted by the posterior mean of their common error
        given the lateral accelerations the simulator has returned since the first control step
        (:func:`sb3_agc.sim.warmup.refine`; about 11 model rows per control step and segment over an episode)
    :param warmup_draws: with ``warmup_offset``, each simulation is rolled out once per node of a Gauss-Hermite rule
        on the offset's posterior (its mean and sd) and backs up the rule's weighted mean of their returns, so that a
        plan is scored over what the offset may be instead of at its mean alone; that many times the rows while the
        context holds warm-up steers (the first 19 control steps), 1: the posterior mean only
    :param warm_start: centre the root proposals on the prior's mean plus the offset from it that this root's previous
        search chose, and offer that previous plan as a candidate (after the prior's own action with
        ``include_prior``); the planner then keeps and refines a feed-forward offset across control steps
    :param handover: with ``warm_start``, plans and ``warmup_steers``, the first control step's search is centred on
        holding the steer the car holds, the estimate of the last warm-up steer (its offset from the prior's action,
        held over the plan), instead of on the prior's action: at the handover the PID knows nothing of the steer the
        simulator played (its warm-up errors are the target's own steps; -0.22 on train 00203, where the car held -1.20),
        and a search centred there cannot reach a steer held far from the PID's within one control step
    :param refine: after the first wave, centre the root's Gaussian draws on its best child so far, with half the
        sigma (a cross-entropy-style refinement of the root action within one search)
    :param plan: a root child is a plan: offsets from the prior's closed-loop action for this many steps (the prior's
        plan plus a smooth perturbation, see ``knots``), the last offset held to the rollout's end, kept and shifted by
        one step to warm-start the next control step (``warm_start``); 0 keeps the paper's form, one offset held
        ``hold`` steps and then the prior alone
    :param knots: a plan's Gaussian perturbation is drawn at this many evenly spaced steps and linearly interpolated
        between them (1: one offset for the whole plan)
    :param recentre: after each wave, the next wave's plans are drawn around the softmax(Q / tau)-weighted mean plan
        of the root's children so far, with sigma times ``sigma_decay`` (MPPI-style refinement inside one control step)
    :param sigma_decay: the factor on sigma per wave with ``recentre``
    :param gauss_newton: after each wave, fit per root a linear model of its children's residuals (the square roots of
        their discounted step costs, whose squares sum to minus the return) over their plans' knot coordinates around
        the best child, and offer the damped Gauss-Newton plan of that model, at full and half step, as the next
        wave's first children; the next wave's draws centre on it (with ``recentre``). Needs plans and exact
        expected-value returns (``transitions=expected``, ``expected_cost``)
    :param damping: the Levenberg-Marquardt damping of ``gauss_newton``, relative to the model's curvature
    :param smooth_cost: a penalty, in cost units, on each simulated step's squared steer change
    :param variance_cost: a penalty, in cost units, on the variance of each simulated step's predicted lateral
        acceleration under the token distribution
    :param leaf_value: the weight of the value function's estimate at a rollout's last state, added to its return
        (discounted as a further step) as the cost-to-go past the horizon; 0: none. Needs a value function (a trained
        model's critic). ``gauss_newton``'s residuals leave it out (an estimate is not a sum of squared step terms), so
        its plans refine the rollouts' own cost and Q ranks them with the estimate
    :param choose: the played action: ``q`` (highest Q), ``visits`` (most visited), ``mean`` (softmax(Q/tau)-weighted),
        or ``fit`` (the peak of a visit-weighted quadratic fit of Q over the root actions, kept within their range)
    :param backend: the model the search's branches step with: ``onnx`` (the scoring model's onnxruntime session) or
        ``torch`` (the differentiable twin, :class:`~sb3_agc.sim.twin.TorchPhysicsModel`); rows are counted alike
    :param device: where the ``torch`` backend runs: ``auto`` (CUDA when torch sees a GPU), ``cpu`` or ``cuda``
    :param carry: with ``warm_start`` and plans, the previous search's this many highest-Q children, shifted by a
        step, are offered again as candidates after the previous plan (an elite population kept across control steps)
    :param gradient_steps: with plans and ``gauss_newton`` (and rollouts other than ``random``), after wave
        ``gradient_wave`` each root's best child's steers are refined as a free steer per step, in this many
        evaluations of the plan's score (expected step costs plus the penalties, discounted) and its exact gradient
        through the torch twin's expected-value rollout, by L-BFGS (:mod:`sb3_agc.search.gradient`); the refined
        steers, as offsets from the rollouts' closed loop (the PID's or the policy's) along the twin's path, are the
        next wave's first child. An evaluation counts three rows per rollout step (a forward and a backward pass):
        ``3 gradient_steps x the rollout's steps`` rows per root
    :param gradient_wave: the wave after which ``gradient_steps`` refines (1: after the first)
    :param seed: seed of the search's own generator
    """

    simulations: int = 10
    depth: int = 3
    guided_tree: bool = True
    horizon: int = 0
    hold: int = 1
    prior: str = "pid"
    rollout: str = "pid"
    sigma: float = 0.1**0.5
    exploration: float = 0.1
    widening_k: float = 2.0
    widening_alpha: float = 0.5
    dirichlet_alpha: float = 0.5
    dirichlet_fraction: float = 0.25
    gamma: float = 0.99
    temperature: float = 1.0
    samples: int = 1
    wave: int = 10
    common_noise: bool = False
    include_prior: bool = False
    expected_cost: bool = False
    transitions: str = "sample"
    nearest_tokens: bool = True
    warmup_steers: bool = False
    warmup_offset: bool = False
    warmup_draws: int = 1
    warm_start: bool = False
    handover: bool = False
    refine: bool = False
    plan: int = 0
    knots: int = 3
    recentre: bool = False
    sigma_decay: float = 0.5
    gauss_newton: bool = False
    damping: float = 0.1
    smooth_cost: float = 0.0
    variance_cost: float = 0.0
    leaf_value: float = 0.0
    choose: str = "q"
    backend: str = "onnx"
    device: str = "auto"
    carry: int = 0
    gradient_steps: int = 0
    gradient_wave: int = 1
    seed: int = 0

    def __post_init__(self):
        for field in dataclasses.fields(self):  # settings arrive from the command line and configs: check their types
            value, kind = getattr(self, field.name), field.type
            if kind is float and isinstance(value, int) and not isinstance(value, bool):
                object.__setattr__(self, field.name, float(value))
            elif not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
                raise AGCError(f"bad search setting: {field.name} must be {TYPES[kind]}, not {value!r}")
        checks = [
            (self.simulations >= 1, "simulations must be at least 1"),
            (self.depth >= 1, "depth must be at least 1"),
            (self.horizon >= 0, "horizon must be at least 0"),
            (self.hold >= 1, "hold must be at least 1"),
            (self.prior in PRIORS, f"prior must be one of {', '.join(PRIORS)}"),
            (self.rollout in ROLLOUTS, f"rollout must be one of {', '.join(ROLLOUTS)}"),
            (self.choose in CHOICES, f"choose must be one of {', '.join(CHOICES)}"),
            (self.transitions in TRANSITIONS, f"transitions must be one of {', '.join(TRANSITIONS)}"),
            (self.backend in BACKENDS, f"backend must be one of {', '.join(BACKENDS)}"),
            (self.device in DEVICES, f"device must be one of {', '.join(DEVICES)}"),
            (self.sigma >= 0, "sigma must be at least 0"),
            (self.widening_k > 0 and 0 <= self.widening_alpha <= 1, "widening needs k > 0 and 0 <= alpha <= 1"),
            (0 < self.gamma <= 1, "gamma must be in (0, 1]"),
            (self.temperature > 0, "temperature must be positive"),
            (self.wave >= 1, "wave must be at least 1"),
            (self.samples >= 1, "samples must be at least 1"),
            (self.plan >= 0 and self.knots >= 1, "plan must be at least 0 and knots at least 1"),
            (self.plan == 0 or (self.guided_tree and self.prior != "uniform"), "plans need guided_tree and a prior"),
            (
                self.plan == 0 or self.rollout not in PRIORS or self.rollout == self.prior,
                "a plan's offsets are from the prior's closed loop, so the rollout must be the prior's law too",
            ),
            (0 < self.sigma_decay <= 1, "sigma_decay must be in (0, 1]"),
            (
                not self.gauss_newton or (self.plan > 0 and self.transitions == "expected" and self.expected_cost),
                "gauss_newton needs plans, transitions=expected and expected_cost",
            ),
            (self.damping >= 0, "damping must be at least 0"),
            (self.warmup_steers or not self.warmup_offset, "warmup_offset refines warmup_steers' estimates: set both"),
            (self.warmup_draws >= 1, "warmup_draws must be at least 1"),
            (self.warmup_offset or self.warmup_draws == 1, "warmup_draws draws warmup_offset's offsets: set both"),
            (self.smooth_cost >= 0 and self.variance_cost >= 0, "smooth_cost and variance_cost must be at least 0"),
            (self.leaf_value >= 0, "leaf_value must be at least 0"),
            (self.carry >= 0, "carry must be at least 0"),
            (self.carry == 0 or (self.plan > 0 and self.warm_start), "carry needs plan > 0 and warm_start"),
            (
                not self.handover or (self.warm_start and self.plan > 0 and self.warmup_steers),
                "handover needs warm_start, plan > 0 and warmup_steers",
            ),
            (self.gradient_steps >= 0, "gradient_steps must be at least 0"),
            (self.gradient_wave >= 1, "gradient_wave must be at least 1"),
            (self.gradient_steps == 0 or self.gauss_newton, "gradient_steps refines gauss_newton's plans: set both"),
            (
                self.gradient_steps == 0 or self.rollout != "random",
                "gradient_steps gives its plans as offsets from the rollouts' closed loop, which random rollouts lack",
            ),
            (self.leaf_value == 0 or self.rollout != "value", "leaf_value adds to rollouts; rollout=value has none"),
        ]
        for ok, message in checks:
            if not ok:
                raise AGCError(f"bad search setting: {message}")

    @property
    def max_children(self) -> int:
        return max(1, int(self.widening_k * self.simulations**self.widening_alpha))

    def replace(self, **changes) -> "SearchConfig":
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise AGCError(f"unknown search setting(s): {', '.join(sorted(unknown))}")
        return dataclasses.replace(self, **changes)


PRESETS: dict[str, SearchConfig] = {
    # Table 3 exactly: depth 3, 10 simulations, sigma^2 0.1, PID-guided sampling and PID below the root.
    "paper": SearchConfig(),
    # Standard A0C: no PID anywhere; uniform proposals at every level and random rollouts.
    "mcts": SearchConfig(prior="uniform", rollout="random", guided_tree=False),
    # Ablation A: guided rollouts, but proposals without the PID.
    "ablation-no-sampling": SearchConfig(prior="uniform"),
    # Ablation B: PID-guided proposals at every level, but random rollouts.
    "ablation-no-rollouts": SearchConfig(rollout="random", guided_tree=False),
}
# The first measured default (v1, zoo_results/planning.md): PID-guided sampling and PID rollouts, planned on
# expected-value transitions so that each root child's return is exact given its actions (no optimizer's curse from
# sampling noise, so one rollout per child and a new child per simulation: widening with k = 1, alpha = 1). The
# root's candidates are the PID's action, the previous step's plan (the PID plus the offset chosen last step) and
# Gaussian draws around that plan; the offset is held 5 steps and the rollouts reach 20 steps, well past the plant's
# 3-5 step delay. Scores are expected step costs. The played action is the softmax(Q / 0.3)-weighted mean of the
# root actions, not the argmax: near-equal candidates are averaged instead of picked by small differences.
PRESETS["guided-mcts-v1"] = SearchConfig(
    simulations=16,
    wave=16,
    widening_k=1.0,
    widening_alpha=1.0,
    sigma=0.05,
    hold=5,
    horizon=17,
    transitions="expected",
    warm_start=True,
    include_prior=True,
    expected_cost=True,
    choose="mean",
    temperature=0.3,
    nearest_tokens=False,
)
# v2: v1's search, but a root child is a 10-step plan of offsets from the PID (a smooth perturbation at 4 knots, its
# last offset held to the rollout's end), the played plan is shifted by a step to warm-start the next control step,
# the 32 simulations come in 4 waves that each recentre the draws on the softmax(Q / tau)-weighted mean plan with half
# the sigma (MPPI-style refinement), and every simulated step pays penalties on its squared steer change (50) and on
# the predicted lateral acceleration's variance (20), in cost units. 626 model rows per control step and segment.
# Chosen on 4 training segments (00100-00103, PID 78.31): v1 65.69, plans without penalties 55.56, smooth 200 55.83,
# smooth 50 53.53, smooth 50 + variance 20 53.08.
PRESETS["guided-mcts-v2"] = PRESETS["guided-mcts-v1"].replace(
    plan=10, knots=4, simulations=32, wave=8, recentre=True, sigma=0.1, smooth_cost=50.0, variance_cost=20.0
)
# v3: v2 plus Gauss-Newton refinement between waves (each later wave's first two children are the damped Gauss-Newton
# plan of a linear model of the children's residuals, at full and half step, and its draws centre on it). Same 626
# rows. On the same 4 training segments: 52.43 against v2's 53.08 (12.86 against 13.96 on the noise-free plant).
PRESETS["guided-mcts-v3"] = PRESETS["guided-mcts-v2"].replace(gauss_newton=True)
# v4: v3 with the expected-value branches' values fed back as their nearest tokens (v1-v3 fed them
# back as the official tokenizer's, half a bin high, and their paths drifted above the sampled plant's mean) and
# rollouts of 12 steps instead of 20. 380 model rows per control step and segment. On the 4 training segments:
# nearest tokens 50.32 (v3 52.43); then horizon 9 (12 steps in all) 49.75, horizon 6 50.16; twice the simulations at
# horizon 17 (1,250 rows) 50.09: more search does not buy more here.
PRESETS["guided-mcts-v4"] = PRESETS["guided-mcts-v3"].replace(nearest_tokens=True, horizon=9)
# v5: v4 whose branches hold estimates of the logged warm-up steers (sb3_agc.sim.warmup) instead of
# the controller's own warm-up outputs, for the model's context in the first 19 control steps. Same 380 rows. On the
# 4 training segments (estimator fitted on 00104-00399): 42.78 against v4's 49.75; with the logged steers themselves
# (an oracle no controller has) 41.12. On the first 20 evaluation segments: 39.19, 0.534 of the PID (v4 0.689).
PRESETS["guided-mcts-v5"] = PRESETS["guided-mcts-v4"].replace(warmup_steers=True)
# v6: v5 whose warm-up estimates are shifted by the posterior mean of their common error, given
# the lateral accelerations the simulator has returned since the first control step (sb3_agc.sim.warmup.refine; its
# prior sd from held-out training segments). On training segments 00100-00109 with an estimator fitted on 00200-00399
# only: 46.02 against v5's 46.44 (the five segments whose estimate is off by more than 0.055 in steer gain 1.0-1.8
# each, the other five lose 0.2-1.1); on eval 00000-00009 33.30 against 33.58, where the logged steers (an oracle)
# give 31.32: the offset is identified about five control steps in, after the first steps have already played it.
PRESETS["guided-mcts-v6"] = PRESETS["guided-mcts-v5"].replace(warmup_offset=True)
# v7: v6 with twice the simulations (eight waves of 8, about 770 model rows per control step and
# segment) and half the variance penalty (10). On training segments 00100-00103 (PID 78.31, seed 0): 41.18 against
# v6's 42.46; at 32 simulations variance 10 gives 41.60 (5: 41.66, 40: 44.15), at variance 20 64 simulations give
# 42.15. On the first 20 evaluation segments: 37.87, 0.516 of the PID (v6 38.99, 0.531); on all 100: 40.47, 0.477.
PRESETS["guided-mcts-v7"] = PRESETS["guided-mcts-v6"].replace(simulations=64, variance_cost=10.0)
# v8: v7 without the variance penalty (its Gauss-Newton residuals keep the variance term). On
# training segments 00100-00103: 40.46 against v7's 41.18, better on all four; on eval 00000-00004 34.87 against 35.31,
# better on all five; on the first 20 evaluation segments 37.40, 0.509 of the PID (v7 37.87). Same 771 rows.
# v7's steers already sit at the local minimum of the token variance (zoo_results/planning.md, session 24), so the
# penalty mostly bent the plans away from the lowest expected cost.
PRESETS["guided-mcts-v8"] = PRESETS["guided-mcts-v7"].replace(variance_cost=0.0)
# v9: v8 whose first wave's best plan is refined by 6 L-BFGS evaluations of its exact gradient
# through the torch twin (gradient_steps), offered as the second wave's first child; 987 model rows per control step
# and segment (v8's 771 plus 216). On training segments 00100-00103: 40.02 and 40.60 on seeds 0 and 1 against v8's 40.78
# and 41.12; on all 100 evaluation segments 39.38, 0.464 of the PID, against v8's 40.08 on the same machine (better on
# 72; a mean per-segment difference of -1.6% +- 0.4%).
PRESETS["guided-mcts-v9"] = PRESETS["guided-mcts-v8"].replace(gradient_steps=6)
# The measured default (v10): v9 whose first control step's search is centred on holding the estimated last warm-up
# steer (handover) instead of on the PID's action, which at the handover knows nothing of the steer held. Same 987
# rows. On train 00100-00103 39.31 against v9's 40.02; on session 16's 8 hard training segments 61.92 against 65.70 and
# 67.70 (seeds 0 and 1; on 00203 49.89 against 71.56 and 94.99, where v9 stepped from the logged -1.20 to -0.65 at the
# first control step); on 60 of the 100 evaluation segments (00000-00029, 00050-00079) 37.77 against v9's 37.70 on
# the same 60 (better on 32, a mean per-segment difference of +0.4% +- 0.35%): a bumpless handover, null where the car
# holds little steer at step 99, as most evaluation segments do.
PRESETS["guided-mcts-v10"] = PRESETS["guided-mcts-v9"].replace(handover=True)
# `guided-mcts` names the measured default under a name of its own too, so that results recorded under the versioned
# name (zoo_results/planning-eval/guided-mcts-v7.jsonl) still say what they hold once the default moves on
PRESETS["guided-mcts"] = PRESETS["guided-mcts-v10"]


def preset(name: str, **changes) -> SearchConfig:
    if name not in PRESETS:
        raise AGCError(f"unknown search preset {name!r}: use one of {', '.join(PRESETS)}")
    return PRESETS[name].replace(**changes)
