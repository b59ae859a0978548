"""The bin-picking model of the binding (no MuJoCo needed) and plants returning trajectories."""

import numpy as np
import pytest

import skill_babbling as sb


@pytest.fixture(scope="module")
def task():
    return sb.BinPicking()


def test_verdicts_match_the_skill_query(task, tmp_path):
    q = np.radians([90.0, -40.0, 0.0, 40.0, 0.0, -50.0, 0.0])
    assert task.collides(q) is False and task.clearance(q) > 0
    assert task.collides(np.zeros(7)) is True
    np.testing.assert_allclose(task.tool_point(np.zeros(7)), [0, 0, 0.31 + 0.893], atol=1e-12)
    qs = np.stack([q, np.zeros(7)])
    assert task.collides(qs).tolist() == [False, True]
    assert task.frames(qs).shape == (2, 9, 3)
    assert task.within_limits(qs).tolist() == [True, True]
    assert not task.within_limits(np.full(7, 4.0))
    assert task.mjcf().startswith("<!--") and "<mujoco" in task.mjcf()


def test_python_plant_with_trajectories_learns_like_the_rust_plant(task):
    e = sb.experiments.bin_picking()

    def plant(actions):
        x, f = e.plant.rollout(actions)
        return x, f, task.motion(actions)

    ours, rust = e.babbler(seed=3), e.babbler(seed=3)
    ours.run(plant, episodes=20, progress=False)
    rust.run(e.plant, episodes=20, progress=False)
    np.testing.assert_array_equal(ours.prototypes, rust.prototypes)
    t = e.test_sets[0].targets
    np.testing.assert_array_equal(ours.predict(t), rust.predict(t))


def test_bad_trajectories_raise(task):
    e = sb.experiments.bin_picking()
    b = e.babbler(seed=1)
    with pytest.raises(ValueError, match=r"trajectories.*shape"):
        b.step(lambda a: (*e.plant.rollout(a), np.zeros((len(a), 5))))
    assert b.episode == 0
