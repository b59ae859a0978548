"""MuJoCo as an independent check of the bin-picking collision model (small budgets)."""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import skill_babbling as sb  # noqa: E402
from skill_babbling.mujoco_bin import MujocoBinPlant, evaluate_motions  # noqa: E402


@pytest.fixture(scope="module")
def task():
    return sb.BinPicking()


@pytest.fixture(scope="module")
def plant(task):
    return MujocoBinPlant(task)


def random_postures(task, n, seed):
    lim = task.joint_limits
    return np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], size=(n, 7))


def test_mjcf_loads_with_seven_joints(task):
    m = mujoco.MjModel.from_xml_string(task.mjcf())
    assert m.njnt == 7 and m.nq == 7 and m.nbody == 8
    np.testing.assert_array_equal(m.jnt_range, task.joint_limits)
    assert m.npair == 27
    # Nothing collides outside the explicit pairs.
    assert (m.geom_contype == 0).all() and (m.geom_conaffinity == 0).all()
    # The bin's convex meshes sit where the cell's boxes are (docs/design.md §5), to float32.
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    expected = {"bin_floor": ([0.32, -0.16, 0.0], [0.64, 0.16, 0.01]),
                "bin_wall_x_max": ([0.63, -0.16, 0.0], [0.64, 0.16, 0.31]),
                "bin_wall_y_min": ([0.33, -0.16, 0.0], [0.63, -0.15, 0.31])}
    for name, (lo, hi) in expected.items():
        g = m.geom(name)
        mesh = m.mesh(m.geom_dataid[g.id])
        v = m.mesh_vert[mesh.vertadr[0]:mesh.vertadr[0] + mesh.vertnum[0]]
        world = d.geom_xpos[g.id] + v @ d.geom_xmat[g.id].reshape(3, 3).T
        np.testing.assert_allclose(world.min(0), lo, atol=1e-8)
        np.testing.assert_allclose(world.max(0), hi, atol=1e-8)
    r = {m.geom(i).name: m.geom_size[i, 0] for i in range(m.ngeom)}
    assert (r["column"], r["upper_arm"], r["forearm"], r["hand"]) == (0.08, 0.065, 0.05, 0.04)


def test_tool_point_and_frames_match_the_library(task, plant):
    q = random_postures(task, 200, 3)
    np.testing.assert_allclose(plant.tool_point(q), task.tool_point(q), rtol=0, atol=1e-6)
    np.testing.assert_allclose(plant.frames(q), task.frames(q), rtol=0, atol=1e-6)


def test_contacts_agree_on_random_postures(task, plant):
    q = random_postures(task, 500, 1)
    lib, muj = task.collides(q), plant.collides(q)
    assert 0.05 < lib.mean() < 0.95  # both verdicts occur
    assert (lib == muj).mean() >= 0.99
    # Disagreements, if any, lie at contact.
    off = lib != muj
    if off.any():
        assert np.abs(task.clearance(q[off])).max() < 2e-3
    # mj_kinematics + mj_collision decide as mj_forward does.
    d = mujoco.MjData(plant.model)
    for row, v in zip(q[:20], muj[:20]):
        d.qpos[:] = row
        mujoco.mj_forward(plant.model, d)
        assert (d.ncon > 0) == v


def test_mujoco_distance_matches_clearance(task, plant):
    q = random_postures(task, 100, 4)
    c = task.clearance(q)
    free = c > 0
    np.testing.assert_allclose(plant.distance(q[free]), np.minimum(c[free], 1.0), atol=1e-6)


def test_plant_matches_the_experiment_plant(task, plant):
    e = sb.experiments.bin_picking()
    rng = np.random.default_rng(5)
    y = e.initial_action + 0.02 * rng.standard_normal((10, e.action_dim)) * np.abs(e.initial_action)
    x_rust, f_rust = e.plant.rollout(y)
    x_muj, f_muj, paths = plant(y)
    np.testing.assert_array_equal(paths, task.motion(y))
    np.testing.assert_allclose(x_muj, x_rust, atol=1e-9)
    np.testing.assert_array_equal(f_muj, f_rust)
    # A straight-up goal hits the ceiling; a non-finite action is infeasible, like in Rust.
    bad = np.tile(e.initial_action, (2, 1))
    bad[0, -7:] = 0.0
    bad[1, 0] = np.nan
    x, f, paths = plant(bad)
    assert not f.any() and np.isnan(x[1]).all() and np.isnan(paths[1]).all()
    with pytest.raises(ValueError, match="shape"):
        plant(np.zeros((2, 5)))


def test_learned_motions_evaluated_on_mujoco(task, plant):
    e = sb.experiments.bin_picking()
    b = e.babbler(seed=1)
    b.run(plant, episodes=30, progress=False)
    # With the motions returned, the path-length criterion weighs and the babbler learns.
    assert len(b.prototypes) > 1
    targets = e.test_sets[0].targets
    r = evaluate_motions(plant, b, targets)
    x, f = e.plant.rollout(b.predict(targets))
    np.testing.assert_array_equal(r["feasible"], f)
    assert r["errors"].shape == (64,) and 0 <= r["collision_free"] <= 1


def test_binding_rejects_bad_postures(task):
    with pytest.raises(ValueError, match="shape"):
        task.collides(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="finite"):
        task.clearance([0, 0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="finite"):
        task.motion(np.full(task.action_dim, np.inf))
    assert task.collides(np.zeros(7)) is True  # straight up: into the ceiling
    assert task.frames(np.zeros(7)).shape == (9, 3)
    assert task.motion(task.initial_action).shape == (task.steps, 7)
