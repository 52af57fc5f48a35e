"""Controllers: the batched PID equals the official per-row one, and challenge controller files run unchanged."""

import numpy as np
import pytest

from sb3_agc.controllers import PAPER_GAINS, PID, BatchPID, controller_factory, load_controller_file
from sb3_agc.errors import AGCError
from sb3_agc.sim.rollout import evaluate

CHALLENGE_PID = '''
from . import BaseController


class Controller(BaseController):
  """A copy of the challenge's controllers/pid.py, as a user would drop it in."""
  def __init__(self,):
    self.p = 0.195
    self.i = 0.100
    self.d = -0.053
    self.error_integral = 0
    self.prev_error = 0

  def update(self, target_lataccel, current_lataccel, state, future_plan):
      assert len(future_plan.lataccel) <= 49 and state.v_ego > -1
      error = (target_lataccel - current_lataccel)
      self.error_integral += error
      error_diff = error - self.prev_error
      self.prev_error = error
      return self.p * error + self.i * self.error_integral + self.d * error_diff
'''


@pytest.mark.parametrize("gains", [(0.195, 0.100, -0.053), PAPER_GAINS])
def test_batched_pid_equals_per_row(gains):
    rng = np.random.default_rng(0)
    rows = [PID(*gains) for _ in range(5)]
    batch = BatchPID.zeros(5, gains)
    for _ in range(50):
        target, current = rng.normal(size=5), rng.normal(size=5)
        expected = [c.update(target[i], current[i], None, None) for i, c in enumerate(rows)]
        np.testing.assert_array_equal(batch.peek(target, current), expected)
        np.testing.assert_array_equal(batch.update(target, current), expected)


def test_challenge_controller_file_matches_builtin_pid(tmp_path, model, segment_files, reference):
    path = tmp_path / "my_pid.py"
    path.write_text(CHALLENGE_PID)
    results = evaluate(model, segment_files[:3], controller_factory(str(path)))
    for r in results:
        assert r["total_cost"] == pytest.approx(reference["pid"][r["name"]]["total_cost"], abs=1e-9)


def test_bad_controller_files(tmp_path):
    with pytest.raises(AGCError, match="no such controller file"):
        load_controller_file(tmp_path / "missing.py")
    broken = tmp_path / "broken.py"
    broken.write_text("import not_a_module_anywhere\n")
    with pytest.raises(AGCError, match="broken.py: cannot load"):
        load_controller_file(broken)
    empty = tmp_path / "empty.py"
    empty.write_text("x = 1\n")
    with pytest.raises(AGCError, match="no Controller class"):
        load_controller_file(empty)
    with pytest.raises(AGCError, match="unknown controller"):
        controller_factory("pdi")
