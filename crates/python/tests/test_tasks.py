"""The registered tasks from Python: listed, built by name, and the fifth task's experiment."""

import numpy as np
import pytest

import skill_babbling as sb


def test_registered_tasks_are_listed_in_order():
    names = [name for name, _ in sb.experiments.tasks()]
    assert names[:5] == ["arm-height", "planar-arm", "via-points", "bin-picking", "lwr-reach"]
    assert all(about for _, about in sb.experiments.tasks())


def test_lwr_reach_experiment_babbles_and_evaluates():
    e = sb.experiments.lwr_reach()
    assert e.name == "lwr-reach"
    assert (e.action_dim, e.outcome_dim) == (7, 3)
    targets = e.test_sets[0].targets
    assert targets.shape[1] == 3 and len(targets) > 100
    b = e.babbler(seed=1)
    b.run(e.plant, episodes=30, progress=False)
    error = e.evaluate(b)
    assert np.isfinite(list(error.values())[0]["median"])
    # The same task by its name, with a setting of its own.
    coarse = sb.experiments.experiment("lwr-reach", reach={"grid_spacing": 0.2})
    assert len(coarse.test_sets[0].targets) < len(targets)


def test_unknown_task_and_bad_task_settings_name_themselves():
    with pytest.raises(ValueError, match="planar-armm"):
        sb.experiments.experiment("planar-armm")
    with pytest.raises(ValueError, match="grid_spacing"):
        sb.experiments.experiment("lwr-reach", reach={"grid_spacing": 9.0})
