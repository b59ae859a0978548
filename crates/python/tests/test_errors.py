"""Wrong inputs raise ValueError/TypeError naming the argument; failures leave the babbler intact."""

import json

import numpy as np
import pytest

import skill_babbling as sb
from conftest import arm, make_babbler


def test_bad_constructor_arguments():
    y = np.zeros(10)
    with pytest.raises(ValueError, match="rollouts"):
        sb.Babbler(y, [0.0, 1.0], rollouts=0)
    with pytest.raises(ValueError, match="gamma"):
        sb.Babbler(y, [0.0, 1.0], gamma=-1)
    with pytest.raises(ValueError, match="sigma_act"):
        sb.Babbler(y, [0.0, 1.0], sigma_act=-0.1)
    with pytest.raises(ValueError, match="sigma_act"):
        sb.Babbler(y, [0.0, 1.0], sigma_act=np.ones(3))
    with pytest.raises(ValueError, match="initial_outcome"):
        sb.Babbler(y, [np.nan, 1.0])
    with pytest.raises(ValueError, match="initial_action"):
        sb.Babbler(np.zeros((2, 5)), [0.0, 1.0])
    with pytest.raises(TypeError, match="initial_action"):
        sb.Babbler("abc", [0.0, 1.0])
    with pytest.raises(ValueError, match="bounds"):
        sb.Babbler(y, [0.0, 1.0], bounds=(np.zeros(3), np.ones(3)))
    with pytest.raises(ValueError, match="learner"):
        sb.Babbler(y, [0.0, 1.0], learner="svm")
    with pytest.raises(ValueError, match="hidden"):
        sb.Babbler(y, [0.0, 1.0], learner=sb.Elm(hidden=0))
    with pytest.raises(TypeError, match="criteria"):
        sb.Babbler(y, [0.0, 1.0], criteria=[42])
    with pytest.raises(ValueError, match="InRegion"):
        sb.Babbler(y, [0.0, 1.0], criteria=[sb.InRegion(lower=[0, 0, 0], upper=[1, 1, 1])])
    with pytest.raises(ValueError, match="alpha"):
        sb.Softmax(lambda x: x[:, 0], alpha=-1)


def test_int_and_float32_converted():
    b = sb.Babbler(np.zeros(10, dtype=np.int64), np.array([1, 0], dtype=np.float32), seed=1)
    p = b.ask()
    b.tell(arm(p.actions).astype(np.float32))
    assert b.episode == 1


def test_bad_shapes():
    b = make_babbler(sb)
    with pytest.raises(ValueError, match="ask"):
        b.tell(np.zeros((10, 2)))
    p = b.ask()
    with pytest.raises(ValueError, match=r"outcomes.*\(10, 2\).*\(10, 3\)"):
        b.tell(np.zeros((10, 3)))
    with pytest.raises(ValueError, match="outcomes"):
        b.tell(np.zeros((9, 2)))
    with pytest.raises(ValueError, match="feasible"):
        b.tell(arm(p.actions), feasible=[True] * 3)
    with pytest.raises(ValueError, match="targets"):
        b.predict(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="targets"):
        b.inside(np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        b.predict(np.array([[np.nan, 0.0]]))
    b.tell(arm(p.actions))  # still pending after the errors
    with pytest.raises(TypeError, match="plant"):
        b.run(42, episodes=1)
    with pytest.raises(ValueError, match="plant outcomes"):
        b.run(lambda a: np.zeros((len(a), 3)), episodes=1)
    with pytest.raises(ValueError, match="episodes"):
        b.run(arm, episodes=-1)
    assert b.episode == 1


def state(b):
    """The babbling state, without the last calibration's measurements (a run that failed
    midway has not measured its skill again)."""
    s = json.loads(b.state_json())
    s.pop("errors", None)
    return json.dumps(s, sort_keys=True)


def test_plant_exception_restores_babbler():
    b = make_babbler(sb)
    b.run(arm, episodes=5, progress=False)
    before = state(b)
    count = [0]

    def flaky(actions):
        count[0] += 1
        if count[0] == 3:
            raise RuntimeError("robot lost")
        return arm(actions)

    with pytest.raises(RuntimeError, match="robot lost") as info:
        b.run(flaky, episodes=10, progress=False)
    assert "flaky" in "".join(__import__("traceback").format_tb(info.tb))
    assert b.episode == 7
    # The failed episode was withdrawn: continuing equals a run that never failed.
    ref = make_babbler(sb)
    ref.run(arm, episodes=7, progress=False)
    assert state(b) == state(ref)
    assert before != state(b)


def test_criterion_exception_restores_babbler():
    def bad(seed, targets, actions, outcomes):
        raise ZeroDivisionError("bad criterion")

    b = make_babbler(sb, criteria=[bad])
    before = state(b)
    with pytest.raises(ZeroDivisionError, match="bad criterion"):
        b.run(arm, episodes=3, progress=False)
    assert state(b) == before
    p = b.ask()
    with pytest.raises(ZeroDivisionError):
        b.tell(arm(p.actions))
    assert state(b) == before and b.episode == 0


def test_criterion_wrong_length():
    b = make_babbler(sb, criteria=[lambda s, t, a, x: np.ones(3)])
    with pytest.raises(ValueError, match="weights"):
        b.run(arm, episodes=1, progress=False)
    assert b.episode == 0


def test_keyboard_interrupt_in_plant():
    b = make_babbler(sb)
    b.run(arm, episodes=4, progress=False)
    ref = state(b)

    def plant(actions):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        b.run(plant, episodes=5, progress=False)
    assert state(b) == ref


def test_bad_experiment_settings():
    with pytest.raises(ValueError, match="experiment"):
        sb.experiments.Experiment("no-such-experiment")
    with pytest.raises(ValueError, match="dof"):
        sb.experiments.planar_arm(dof=0)
    with pytest.raises(ValueError):
        sb.experiments.planar_arm(no_such_setting=1)


@pytest.fixture
def sigint_raises():
    """Python's own SIGINT handler, as in an interactive session, whatever the test runner's
    environment: a process started in the background with SIGINT ignored keeps it ignored, and
    `_thread.interrupt_main` then does nothing."""
    import signal

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def test_ctrl_c_between_episodes_stops_cleanly(sigint_raises):
    import _thread

    b = make_babbler(sb)

    def cb(report):
        if report.episode == 3:
            _thread.interrupt_main()  # as Ctrl-C: a pending SIGINT

    with pytest.raises(KeyboardInterrupt):
        b.run(arm, episodes=50, callback=cb, progress=False)
    assert b.episode == 3
    ref = make_babbler(sb)
    ref.run(arm, episodes=3, progress=False)
    assert state(b) == state(ref)


def test_no_panic_reaches_python():
    b = make_babbler(sb)
    # Absurd inputs are errors, never a Rust panic (pyo3's PanicException).
    with pytest.raises(ValueError):
        b.predict(np.zeros((0, 3)))
    assert b.predict(np.zeros((0, 2))).shape == (0, 10)
    try:
        b.run(lambda a: np.full((len(a), 2), 1e300), episodes=2, progress=False)
    except ValueError:
        pass  # a diverged model is reported as an error


def test_ctrl_c_stops_run_experiment(tmp_path, sigint_raises):
    import _thread
    import threading

    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt, match="resume"):
            sb.run_experiment("planar-arm", episodes=10_000_000, out=tmp_path / "run")
    finally:
        timer.cancel()
    assert (tmp_path / "run" / "checkpoint.json").exists()
