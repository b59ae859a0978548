import numpy as np
import pytest

N = 10


def arm_ranges(n=N):
    lower = np.array([-0.3 * np.pi] + [0.0] * (n - 1))
    upper = np.array([0.3 * np.pi] + [2 * np.pi / (n - 1)] * (n - 1))
    return lower, upper


def arm(actions):
    """A planar arm with n links of length 1/n: joint angles (R, n) rad -> hand (R, 2) m."""
    q = np.atleast_2d(actions)
    n = q.shape[1]
    link = 1.0 / n
    phi = np.zeros(len(q))
    x = np.zeros(len(q))
    y = np.zeros(len(q))
    # Summed link by link, base to tip, as the library's arm: np.cumsum and np.sum would
    # round differently in the last bit, which 1000 episodes amplify to ~1e-11.
    for i in range(n):
        phi = phi + q[:, i]
        x = x + link * np.cos(phi)
        y = y + link * np.sin(phi)
    return np.stack([x, y], axis=1)


@pytest.fixture
def numpy_arm():
    lower, upper = arm_ranges()
    y_ini = 0.5 * (lower + upper)
    return arm, y_ini, (lower, upper)


def make_babbler(sb, **kw):
    lower, upper = arm_ranges()
    y_ini = 0.5 * (lower + upper)
    settings = dict(rollouts=10, gamma=0.1, sigma_act=0.2, sigma_task=0.75 * 0.1,  # σ_tsk = 0.75 γ, as the built-in arm (0.075 + 1 ulp)
                    bounds=(lower, upper), seed=1)
    settings.update(kw)
    return sb.Babbler(y_ini, arm(y_ini)[0], **settings)
