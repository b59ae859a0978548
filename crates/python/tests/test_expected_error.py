"""The expected error: measured when a run ends, saved with the skill, and honest about it."""

import numpy as np
import pytest

import skill_babbling as sb
from conftest import arm, make_babbler


def rank_correlation(a, b):
    ra = np.argsort(np.argsort(a))
    rb = np.argsort(np.argsort(b))
    return np.corrcoef(ra, rb)[0, 1]


def test_run_measures_the_skill_and_the_expected_error_ranks_targets():
    b = make_babbler(sb)
    plain = make_babbler(sb, probes=0)
    b.run(arm, episodes=300, progress=False)
    plain.run(arm, episodes=300, progress=False)
    # The probes teach nothing: the same skill as without them.
    grid = np.stack(np.meshgrid(np.linspace(-0.2, 0.8, 12), np.linspace(0.0, 0.9, 12)), -1).reshape(-1, 2)
    np.testing.assert_array_equal(b.predict(grid), plain.predict(grid))
    expected = b.expected_error(grid)
    assert expected.shape == (len(grid),) and np.all(np.isfinite(expected)) and np.all(expected >= 0)
    assert isinstance(b.expected_error(grid[0]), float)
    measured = np.linalg.norm(arm(b.predict(grid)) - grid, axis=1)
    rho = rank_correlation(expected, measured)
    assert rho > 0.5, rho
    with pytest.raises(ValueError, match="calibrate"):
        plain.expected_error(grid)
    # Calibrating by hand measures at least one probe per prototype (with probes=0), and
    # the default babbler's own calibration again gives the same numbers.
    assert plain.calibrate(arm) == len(plain.prototypes)
    assert np.all(np.isfinite(plain.expected_error(grid)))
    assert b.calibrate(arm) == 3 * len(b.prototypes)
    np.testing.assert_array_equal(b.expected_error(grid), expected)


def test_saved_skill_keeps_the_expected_error(tmp_path):
    b = make_babbler(sb)
    b.run(arm, episodes=100, progress=False)
    b.save(tmp_path / "mine")
    s = sb.load(tmp_path / "mine")
    t = np.array([[0.3, 0.5], [1.5, 1.5]])
    np.testing.assert_array_equal(s.expected_error(t), b.expected_error(t))
    assert s.query([0.3, 0.5])["expected_error"] == pytest.approx(b.expected_error([0.3, 0.5]))
    # Farther out, at least the distance beyond the explored workspace.
    assert s.expected_error([1.5, 1.5]) > 0.5


def test_experiment_skill_query_has_the_expected_error(tmp_path):
    e = sb.experiments.planar_arm()
    b = e.babbler(seed=1)
    b.run(e.plant, episodes=60, progress=False)
    b.save(tmp_path / "run")
    answer = sb.load(tmp_path / "run").query([0.3, 0.5])
    assert answer["expected_error"] > 0 and answer["error"] is not None


def test_bad_probes_are_refused_by_name():
    for bad in (-1, 101):
        with pytest.raises(ValueError, match=rf"`probes` = {bad}: must be an integer in \[0, 100\]"):
            make_babbler(sb, probes=bad)
