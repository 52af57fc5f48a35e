"""The policy's observation, built from what the official controller interface shows.

This module imports nothing but numpy: ``agc-zoo export --format challenge`` copies its source into the exported
controller file, so the env and a challenge controller build their observations with the same code.

Observation layout (304 float32 values, the paper's size), at control step ``t``:

====================  =====  ================================================================
slice                 size   content
====================  =====  ================================================================
0                     1      target lateral acceleration at ``t``
1                     1      current lateral acceleration (the result of step ``t - 1``)
2                     1      v_ego at ``t`` / 30
3                     1      a_ego at ``t``
4                     1      roll lateral acceleration at ``t``
5:54                  49     future target, rows ``t+1 .. t+49`` (repeating the last row past the end)
54:103                49     future roll lateral acceleration
103:152               49     future v_ego / 30
152:201               49     future a_ego
201:251               50     the last 50 steer actions, oldest first; for warm-up steps (before step 100), whose
                             logged steer a controller is never shown, 0 or (the ``warmup_steers`` option) estimates
                             read off the shown lateral accelerations and states (``sb3_agc.sim.warmup``)
251:301               50     the last 50 lateral accelerations, oldest first
301                   1      PID error ``target - current``
302                   1      PID integral including this step's error, / 10
303                   1      PID previous error
====================  =====  ================================================================

Lateral accelerations are in m/s^2 (mostly within +-3), steer within +-2; speed is scaled to about [0, 1.3] and the
integral by 1/10, so that all features are of order one. The PID action is linear in the last three features.
"""

import numpy as np

PLAN_STEPS = 49
HISTORY = 50
OBS_SIZE = 5 + 4 * PLAN_STEPS + 2 * HISTORY + 3
V_SCALE = 1 / 30
INTEGRAL_SCALE = 1 / 10
PAST_LATACCEL = slice(5 + 4 * PLAN_STEPS + HISTORY, 5 + 4 * PLAN_STEPS + 2 * HISTORY)  # the columns 251:301


def observation(target, current, state, future, past_action, past_lataccel, integral, prev_error) -> np.ndarray:
    """Observations ``[rows, OBS_SIZE]`` for rows of controller inputs.

    :param target: target lateral acceleration ``[rows]``
    :param current: current lateral acceleration ``[rows]``
    :param state: ``(roll_lataccel, v_ego, a_ego)``, each ``[rows]``
    :param future: ``(lataccel, roll_lataccel, v_ego, a_ego)`` of the plan, each ``[rows, PLAN_STEPS]`` (padded)
    :param past_action: ``[rows, HISTORY]`` steer actions, oldest first, 0 or estimates for warm-up steps
    :param past_lataccel: ``[rows, HISTORY]`` lateral accelerations, oldest first
    :param integral: the PID's error integral before this step ``[rows]``
    :param prev_error: the PID's previous error ``[rows]``
    """
    roll, v_ego, a_ego = state
    plan_target, plan_roll, plan_v, plan_a = future
    error = target - current
    columns = [target, current, v_ego * V_SCALE, a_ego, roll, error, (integral + error) * INTEGRAL_SCALE, prev_error]
    scalars = [np.asarray(c, dtype=np.float64)[:, None] for c in columns]
    parts = [*scalars[:5], plan_target, plan_roll, plan_v * V_SCALE, plan_a, past_action, past_lataccel, *scalars[5:]]
    return np.concatenate(parts, axis=1).astype(np.float32)
