"""Babble a 10-joint planar arm written in NumPy, then reach a target with the learned skill."""

import numpy as np
import skill_babbling as sb

N = 10
lower = np.r_[-0.3 * np.pi, np.zeros(N - 1)]  # joint ranges, rad
upper = np.r_[0.3 * np.pi, np.full(N - 1, 2 * np.pi / (N - 1))]


def arm(q):
    """Joint angles (R, N) rad -> hand positions (R, 2) m; links 1/N m."""
    phi = np.cumsum(q, axis=1)
    return np.stack([np.cos(phi).sum(1), np.sin(phi).sum(1)], axis=1) / N


y_ini = (lower + upper) / 2  # the demonstration
b = sb.Babbler(y_ini, arm(y_ini[None])[0], rollouts=10, gamma=0.1, sigma_act=0.2,
               bounds=(lower, upper), seed=1)
b.run(arm, episodes=1000)

target = np.array([[0.4, 0.6]])
q = b.predict(target)
print(f"{len(b.prototypes)} prototypes; error at {target[0]}: "
      f"{np.linalg.norm(arm(q) - target) * 100:.2f} cm, explored: {b.inside(target)[0]}")
