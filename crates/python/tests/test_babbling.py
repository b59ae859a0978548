"""Real babbling from Python: a NumPy planar arm against the library's own arm."""

import copy
import pickle

import numpy as np
import pytest

import skill_babbling as sb
from conftest import arm, make_babbler

EPISODES = 1000


@pytest.fixture(scope="module")
def builtin():
    exp = sb.experiments.planar_arm()
    b = exp.babbler(seed=1)
    b.run(exp.plant, episodes=EPISODES, progress=False)
    return exp, b


@pytest.fixture(scope="module")
def numpy_run():
    b = make_babbler(sb)
    b.run(arm, episodes=EPISODES, progress=False)
    return b


def test_numpy_arm_equals_builtin_arm(builtin, numpy_run):
    exp, reference = builtin
    ours = exp.evaluate(numpy_run)
    theirs = exp.evaluate(reference)
    assert set(ours) == {t.name for t in exp.test_sets}
    for name in theirs:
        for key in ("mean", "median", "max"):
            assert ours[name][key] == pytest.approx(theirs[name][key], rel=1e-12, abs=0)
    assert theirs["margin5cm"]["median"] < 0.05  # metres
    assert numpy_run.prototypes.shape == reference.prototypes.shape


def test_builtin_equals_run_experiment(builtin, tmp_path):
    exp, reference = builtin
    summary = sb.run_experiment("planar-arm", seed=1, episodes=EPISODES, out=tmp_path / "run")
    ours = exp.evaluate(reference)
    final = {s["name"]: s["error"] for s in summary["final_evaluation"]["sets"]}
    for name, err in ours.items():
        assert err["mean"] == pytest.approx(final[name]["mean"], rel=1e-12, abs=0)
    assert (tmp_path / "run" / "skill.json").exists()
    assert (tmp_path / "run" / "summary.json").exists()
    assert summary["episodes"] == EPISODES


def test_ask_tell_equals_run(numpy_run):
    b = make_babbler(sb)
    for _ in range(EPISODES):
        p = b.ask()
        assert p.targets.shape == (10, 2) and p.actions.shape == (10, 10)
        assert p.targets.dtype == np.float64
        report = b.tell(arm(p.actions))
    assert report.episode == EPISODES
    np.testing.assert_array_equal(b.prototypes, numpy_run.prototypes)
    targets = np.random.default_rng(0).uniform(-0.5, 0.5, (50, 2))
    np.testing.assert_array_equal(b.predict(targets), numpy_run.predict(targets))


def test_predict_inside_prototypes(numpy_run):
    b = numpy_run
    t = np.array([[0.5, 0.3], [5.0, 5.0]])
    y = b.predict(t)
    assert y.shape == (2, 10)
    assert b.predict(t[0]).shape == (10,)
    assert b.predict(t.astype(np.float32)).shape == (2, 10)
    inside = b.inside(t)
    assert inside.dtype == bool and list(inside) == [True, False]
    reached = arm(y[:1])[0]
    assert np.linalg.norm(reached - t[0]) < 0.05
    assert b.prototypes.ndim == 2 and b.prototypes.shape[1] == 2
    assert b.episode == EPISODES


def test_pickle_continues_exactly():
    a = make_babbler(sb)
    a.run(arm, episodes=50, progress=False)
    a.ask()  # a pending proposal survives pickling
    b = pickle.loads(pickle.dumps(a))
    c = copy.deepcopy(a)
    for x in (a, b, c):
        x.run(arm, episodes=50, progress=False)
    np.testing.assert_array_equal(a.prototypes, b.prototypes)
    np.testing.assert_array_equal(a.prototypes, c.prototypes)
    t = np.array([[0.4, 0.4]])
    np.testing.assert_array_equal(a.predict(t), b.predict(t))
    assert b.episode == 100


def test_pickle_experiment_babbler():
    exp = sb.experiments.planar_arm()
    a = exp.babbler(seed=3)
    a.run(exp.plant, episodes=20, progress=False)
    b = pickle.loads(pickle.dumps(a))
    a.run(exp.plant, episodes=20, progress=False)
    b.run(exp.plant, episodes=20, progress=False)
    np.testing.assert_array_equal(a.prototypes, b.prototypes)
    assert b.experiment == "planar-arm"


def test_callback_and_stop():
    b = make_babbler(sb)
    seen = []

    def cb(report):
        seen.append(report.episode)
        assert report.outcomes.shape == (10, 2)
        assert report.weights.shape == (10,)
        b.predict(np.zeros(2))  # the babbler may be used inside the callback
        return report.episode < 7 or False

    assert b.run(arm, episodes=100, callback=cb, progress=False) == 7
    assert seen == list(range(1, 8)) and b.episode == 7


def test_plant_with_feasible_and_criteria():
    calls = []

    def plant(actions):
        x = arm(actions)
        return x, x[:, 1] > -10

    def crit(seed, targets, actions, outcomes):
        calls.append((seed.shape, targets.shape, actions.shape, outcomes.shape))
        return np.ones(len(targets))

    b = make_babbler(sb, criteria=[sb.Feasible(), sb.Direction(), crit,
                                   sb.InRegion(lower=[-2, -2], upper=[2, 2]),
                                   sb.InRegion(lambda x: x[:, 0] > -5),
                                   sb.Softmax(lambda x: np.abs(x).sum(axis=1), alpha=0.1)])
    b.run(plant, episodes=20, progress=False)
    assert calls[0] == ((2,), (10, 2), (10, 10), (10, 2))
    assert len(b.criteria) == 7 and b.criteria[0] == "efficiency"
    c = pickle.loads(pickle.dumps(make_babbler(sb, criteria=[sb.Feasible(), sb.InRegion(lower=[-2, -2], upper=[2, 2])])))
    assert len(c.criteria) == 3


def test_invalid_outcomes_counted():
    b = make_babbler(sb)
    p = b.ask()
    x = arm(p.actions)
    x[2] = np.nan
    x[5, 1] = np.inf
    report = b.tell(x)
    assert report.invalid == 2
    assert report.weights[2] == 0 and report.weights[5] == 0


def test_llm_and_learner_objects():
    for learner in ("llm", sb.Llm(learning_rate=0.5), sb.Elm(hidden=50)):
        b = make_babbler(sb, learner=learner)
        b.run(arm, episodes=30, progress=False)
        assert b.predict(np.zeros((3, 2))).shape == (3, 10)
    assert make_babbler(sb, learner="llm").learner == "llm"


def test_hybrid_learner_by_name_and_object(tmp_path):
    for learner in ("hybrid", sb.Hybrid(radius=0.2, elm=sb.Elm(hidden=50))):
        b = make_babbler(sb, learner=learner)
        b.run(arm, episodes=30, progress=False)
        assert b.learner == "hybrid"
        assert b.predict(np.zeros((3, 2))).shape == (3, 10)
    # Its partial settings are completed from the defaults, its unknown ones refused.
    with pytest.raises(ValueError, match="radius"):
        make_babbler(sb, learner=sb.Hybrid(radius=-1.0))
    # It pickles and continues exactly, and its saved skill answers as the babbler does.
    a = make_babbler(sb, learner="hybrid")
    a.run(arm, episodes=40, progress=False)
    c = pickle.loads(pickle.dumps(a))
    for x in (a, c):
        x.run(arm, episodes=20, progress=False)
    t = np.array([[0.4, 0.4], [0.2, 0.6]])
    np.testing.assert_array_equal(a.predict(t), c.predict(t))
    skill = sb.load(a.save(tmp_path / "hybrid"))
    np.testing.assert_array_equal(skill.predict(t), a.predict(t))


def test_dmp():
    t = np.linspace(0, 1, 50)
    demo = np.stack([t, np.sin(np.pi * t)], axis=1)
    d = sb.Dmp.fit(demo)
    assert d.weights.shape == (2, 10)
    motion = d.rollout()
    assert motion.shape == (50, 2)
    assert np.abs(motion - demo).max() < 0.1
    assert d.rollout(d.weights, steps=80).shape == (80, 2)
    with pytest.raises(ValueError, match="demo"):
        sb.Dmp.fit(np.where(demo > 0.5, np.nan, demo))


def test_other_experiments_build():
    for e in (sb.experiments.arm_height(), sb.experiments.via_points(), sb.experiments.bin_picking()):
        b = e.babbler(seed=1)
        b.run(e.plant, episodes=3, progress=False)
        errors = e.evaluate(b)
        assert set(errors) == {t.name for t in e.test_sets}
        for t in e.test_sets:
            assert t.targets.shape[1] == e.outcome_dim


def test_progress_text(capsys):
    b = make_babbler(sb)
    b.run(arm, episodes=5, progress=True)
    assert "5/5 episodes" in capsys.readouterr().err
    b.run(arm, episodes=5, progress=False)
    assert capsys.readouterr().err == ""


def test_experiment_plant_drives_custom_babbler(numpy_run):
    exp = sb.experiments.planar_arm()
    seen = []
    b = make_babbler(sb, criteria=[lambda s, t, a, x: seen.append(1) or np.ones(len(t))])
    b.run(exp.plant, episodes=50, progress=False)  # runs in Rust, the criterion in Python
    ref = make_babbler(sb)
    ref.run(arm, episodes=50, progress=False)
    np.testing.assert_array_equal(b.prototypes, ref.prototypes)
    assert len(seen) == 50
    np.testing.assert_allclose(exp.plant(b.predict(np.zeros((2, 2)))), arm(b.predict(np.zeros((2, 2)))),
                               rtol=0, atol=1e-15)


STRATEGIES = ["skill-babbling", "competence-seeds", "adaptive-noise", "competence-adaptive",
              "motor-babbling", "goal-babbling", "random-goal-nn", "sagg-riac"]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_runs_and_pickles_exactly(strategy):
    box = (np.array([-1.0, -1.0]), np.array([1.0, 1.0]))  # the 1 m arm's reach
    a = make_babbler(sb, strategy=strategy, outcome_bounds=box)
    assert a.strategy == strategy
    a.run(arm, episodes=30, progress=False)
    a.ask()  # the strategy's pending state survives pickling
    b = pickle.loads(pickle.dumps(a))
    for x in (a, b):
        x.run(arm, episodes=30, progress=False)
    assert b.strategy == strategy and b.episode == 60
    np.testing.assert_array_equal(a.prototypes, b.prototypes)
    t = np.array([[0.4, 0.4]])
    np.testing.assert_array_equal(a.predict(t), b.predict(t))


def test_paper_strategy_by_name_equals_the_default():
    a, b = make_babbler(sb), make_babbler(sb, strategy="skill-babbling")
    a.run(arm, episodes=40, progress=False)
    b.run(arm, episodes=40, progress=False)
    np.testing.assert_array_equal(a.prototypes, b.prototypes)


def test_strategy_settings_and_their_errors():
    b = make_babbler(sb, strategy={"kind": "goal-babbling", "home_probability": 0.3, "step": 0.05})
    b.run(arm, episodes=5, progress=False)
    with pytest.raises(ValueError, match=r"goal-babbling\.home_probability.*1\.5"):
        make_babbler(sb, strategy={"kind": "goal-babbling", "home_probability": 1.5})
    with pytest.raises(ValueError, match="unknown field"):
        make_babbler(sb, strategy={"kind": "sagg-riac", "max_goal": 10})
    with pytest.raises(ValueError, match="strategy.*goal-babbling"):
        make_babbler(sb, strategy="goal_babbling")
    with pytest.raises(ValueError, match="kind"):
        make_babbler(sb, strategy={"home_probability": 0.3})
    with pytest.raises(TypeError, match="strategy"):
        make_babbler(sb, strategy=3)
    # SAGG-RIAC splits the outcome box: without one it says so.
    with pytest.raises(ValueError, match="sagg-riac"):
        make_babbler(sb, strategy="sagg-riac")


def test_experiment_strategy_from_settings(tmp_path):
    exp = sb.experiments.planar_arm(dof=3, strategy="sagg-riac", **{"sagg-riac": {"max_goals": 8}})
    b = exp.babbler(seed=2)
    assert b.strategy == "sagg-riac"
    b.run(exp.plant, episodes=20, progress=False)
    summary = sb.run_experiment("planar-arm", seed=2, episodes=20, out=tmp_path / "run",
                                settings={"dof": 3, "strategy": "sagg-riac",
                                          "sagg-riac": {"max_goals": 8}})
    assert summary["strategy"] == "sagg-riac"
    with pytest.raises(ValueError, match="sagg-riac.max_goals"):
        sb.experiments.planar_arm(dof=3, strategy="sagg-riac", **{"sagg-riac": {"max_goals": 1}})
