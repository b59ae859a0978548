"""Saved skills: Python <-> CLI."""

import json
import os
import subprocess

import numpy as np
import pytest

import skill_babbling as sb
from conftest import arm, make_babbler

CLI = os.environ.get("SKILL_BABBLING_CLI")
needs_cli = pytest.mark.skipif(not CLI or not os.path.exists(CLI), reason="SKILL_BABBLING_CLI not set")


def test_custom_skill_roundtrip(tmp_path):
    b = make_babbler(sb)
    b.run(arm, episodes=50, progress=False)
    path = b.save(tmp_path / "mine")
    assert path.name == "skill.json"
    s = sb.load(tmp_path / "mine")
    t = np.array([[0.3, 0.5], [0.1, 0.2]])
    np.testing.assert_array_equal(s.predict(t), b.predict(t))
    np.testing.assert_array_equal(s.inside(t), b.inside(t))
    np.testing.assert_array_equal(s.prototypes, b.prototypes)
    assert s.experiment is None
    # No registered task: the query predicts but has no plant to execute on.
    answer = s.query([0.3, 0.5])
    np.testing.assert_array_equal(answer["action"], b.predict(np.array([0.3, 0.5])))
    assert answer["reached"] is None and answer["error"] is None


def test_experiment_skill_roundtrip(tmp_path):
    e = sb.experiments.planar_arm()
    b = e.babbler(seed=1)
    b.run(e.plant, episodes=50, progress=False)
    b.save(tmp_path / "run")
    s = sb.load(tmp_path / "run" / "skill.json")
    assert s.experiment == "planar-arm"
    t = np.array([[0.3, 0.5]])
    np.testing.assert_array_equal(s.predict(t), b.predict(t))
    answer = s.query([0.3, 0.5])
    assert answer["action"] == pytest.approx(list(b.predict(t)[0]), rel=1e-12)


def test_load_errors(tmp_path):
    with pytest.raises(OSError):
        sb.load(tmp_path / "nothing")
    (tmp_path / "bad.json").write_text("{}")
    with pytest.raises(ValueError):
        sb.load(tmp_path / "bad.json")


@needs_cli
def test_cli_skill_loads_in_python(tmp_path):
    out = tmp_path / "cli-run"
    subprocess.run([CLI, "run", "planar-arm", "--episodes", "100", "--seed", "1", "--out", str(out)],
                   check=True, capture_output=True)
    s = sb.load(out)
    e = sb.experiments.planar_arm()
    b = e.babbler(seed=1)
    b.run(e.plant, episodes=100, progress=False)
    t = e.test_sets[0].targets
    np.testing.assert_array_equal(s.predict(t), b.predict(t))
    np.testing.assert_array_equal(s.prototypes, b.prototypes)


@needs_cli
def test_python_skill_queried_by_cli(tmp_path):
    e = sb.experiments.planar_arm()
    b = e.babbler(seed=1)
    b.run(e.plant, episodes=100, progress=False)
    b.save(tmp_path / "py-run")
    res = subprocess.run([CLI, "query", str(tmp_path / "py-run"), "--target", "0.3,0.5", "--json"],
                         check=True, capture_output=True, text=True)
    answer = json.loads(res.stdout)
    if isinstance(answer, list):
        answer = answer[0]
    np.testing.assert_allclose(answer["action"], b.predict(np.array([0.3, 0.5])), rtol=1e-12)
    assert answer["reached"] == pytest.approx(list(e.plant(b.predict(np.array([[0.3, 0.5]])))[0]), rel=1e-12)


@needs_cli
def test_custom_python_skill_queried_by_cli(tmp_path):
    b = make_babbler(sb)
    b.run(arm, episodes=50, progress=False)
    b.save(tmp_path / "mine")
    res = subprocess.run([CLI, "query", str(tmp_path / "mine"), "--target", "0.3,0.5", "--json"],
                         check=True, capture_output=True, text=True)
    answer = json.loads(res.stdout)
    np.testing.assert_allclose(answer["action"], b.predict(np.array([0.3, 0.5])), rtol=1e-12)
    assert answer["reached"] is None
    text = subprocess.run([CLI, "query", str(tmp_path / "mine"), "--target", "0.3,0.5"],
                          check=True, capture_output=True, text=True).stdout
    assert "not a registered task" in text


ASK_TELL = os.environ.get("SKILL_BABBLING_ASK_TELL")


@pytest.mark.skipif(not ASK_TELL or not os.path.exists(ASK_TELL), reason="SKILL_BABBLING_ASK_TELL not set")
def test_skill_of_a_hand_built_rust_babbler_loads(tmp_path):
    """The `ask_tell` example babbles by hand in Rust and saves its skill: Python reads it."""
    path = tmp_path / "rust-skill.json"
    out = subprocess.run([ASK_TELL, str(path)], check=True, capture_output=True, text=True).stdout
    s = sb.load(path)
    assert s.experiment is None
    # The example's first line of answers: "target [0.5, 0.5] -> joints [a, b, c] -> ...".
    line = next(ln for ln in out.splitlines() if ln.startswith("target [0.5, 0.5]"))
    joints = [float(v) for v in line.split("joints [")[1].split("]")[0].split(",")]
    np.testing.assert_allclose(s.predict(np.array([0.5, 0.5])), joints, atol=5e-4)
    if CLI and os.path.exists(CLI):
        res = subprocess.run([CLI, "query", str(path), "--target", "0.5,0.5", "--json"],
                             check=True, capture_output=True, text=True)
        np.testing.assert_allclose(json.loads(res.stdout)["action"], s.predict(np.array([0.5, 0.5])),
                                   rtol=1e-12)


def test_skill_files_of_the_former_python_format_still_load(tmp_path):
    """Earlier versions saved Python babblers as `skill-babbling/python-skill` v1: the
    constructor's settings beside the models. The same content in that layout still loads."""
    b = make_babbler(sb)
    b.run(arm, episodes=30, progress=False)
    b.save(tmp_path / "new")
    new = json.loads((tmp_path / "new" / "skill.json").read_text())
    old = {
        "format": "skill-babbling/python-skill",
        "version": 1,
        "settings": new["babbler"]["binding"],
        "model": new["model"],
        "workspace": new["workspace"],
    }
    (tmp_path / "old.json").write_text(json.dumps(old))
    s = sb.load(tmp_path / "old.json")
    t = np.array([[0.3, 0.5], [0.1, 0.2]])
    np.testing.assert_array_equal(s.predict(t), b.predict(t))
    assert s.experiment is None
