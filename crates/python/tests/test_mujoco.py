"""The MuJoCo Pusher-v5 plants and their examples (skipped without mujoco and gymnasium)."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")

from skill_babbling.mujoco import (  # noqa: E402
    PusherPush,
    PusherReach,
    model_path,
    reach_demonstration,
)


@pytest.fixture(scope="module")
def reach():
    return PusherReach()


def goals(plant, n, seed=0):
    lo, hi = plant.bounds
    rng = np.random.default_rng(seed)
    return np.clip(reach_demonstration() + rng.uniform(-0.5, 0.5, (n, 7)), lo, hi)


def test_model_from_gymnasium(reach):
    assert os.path.isfile(model_path())
    m = reach.model
    assert m.nu == 7 and m.opt.timestep == pytest.approx(0.01)
    np.testing.assert_allclose(m.actuator_ctrlrange, [[-2, 2]] * 7)
    for body in ("tips_arm", "object", "goal"):
        m.body(body)
    lo, hi = reach.bounds
    np.testing.assert_allclose(lo[3], -2.3213) and np.testing.assert_allclose(hi[1], 1.3963)


def test_outcome_is_forward_kinematics_of_settled_posture(reach):
    g = goals(reach, 10)
    x = reach(g)
    assert x.shape == (10, 3) and reach.last_settled.all()
    fk = reach.sim.tips(reach.last_qpos)  # mujoco.mj_kinematics of the settled posture
    assert np.abs(x - fk).max() < 1e-3
    # without gravity the PD settles on its goal
    assert np.abs(reach.last_qpos - g).max() < 0.01


def test_python_loop_equals_rollout(reach):
    g = goals(reach, 3, seed=1)
    a = reach(g)
    b = PusherReach(backend="python", substeps=1)(g)
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_reach_babbling_beats_demonstration(tmp_path):
    from skill_babbling.examples import pusher_reach

    out = tmp_path / "reach"
    summary = pusher_reach.main(["--episodes", "150", "--seed", "1", "--out", str(out),
                                 "--spacing", "0.1", "--eval-every", "50", "--no-progress"])
    lines = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    evals = [line["evaluation"] for line in lines if "evaluation" in line]
    assert [e["episode"] for e in evals] == [0, 50, 100, 150]
    first = evals[0]["sets"][0]["error"]["median"]
    assert summary["median"] < first / 5  # ~30 cm -> ~1 cm
    for f in ("settings.json", "episodes.jsonl", "checkpoint.json", "skill.json",
              "summary.json", "results.json"):
        assert (out / f).exists()
    assert [line["episode"] for line in lines] == list(range(151))
    assert 0.5 < summary["plant_share"] < 1.0


def test_push_demonstration_moves_object():
    p = PusherPush()
    x = p(p.initial_action[None])
    assert np.isfinite(x).all()
    assert p.last_moved[0] > 0.05  # metres: the demonstration pushes the object ~12 cm
    # the DMP reproduces the hand-designed joint trajectory
    assert np.abs(p.dmp.rollout() - p.demo).max() < 0.05


def test_push_entry_point_writes_summary(tmp_path):
    out = tmp_path / "push"
    env = dict(os.environ)
    subprocess.run([sys.executable, "-m", "skill_babbling.examples.pusher_push", "--episodes", "5",
                    "--seed", "2", "--out", str(out), "--no-progress"], check=True, env=env,
                   capture_output=True, timeout=120)
    s = json.loads((out / "results.json").read_text())
    assert s["episodes"] == 5
    for k in ("median", "mean", "p25", "p75", "seconds", "time_per_episode", "plant_share"):
        assert isinstance(s[k], float) and math.isfinite(s[k]), k
    summary = json.loads((out / "summary.json").read_text())
    assert summary["experiment"] == "pusher-push" and summary["episodes"] == 5
