"""Ask and tell: the caller owns the control loop (a robot, a simulator stepping on its own)."""

import numpy as np
import skill_babbling as sb


def execute_on_robot(actions):
    """Stands for a real robot: a 2-joint arm with unit links; NaN marks a failed execution."""
    a, b = actions[:, 0], actions[:, 0] + actions[:, 1]
    x = np.stack([np.cos(a) + np.cos(b), np.sin(a) + np.sin(b)], axis=1)
    x[np.random.default_rng().random(len(x)) < 0.02] = np.nan  # an occasional failed rollout
    return x


y_ini = np.array([0.5, 1.0])
b = sb.Babbler(y_ini, execute_on_robot(y_ini[None])[0], rollouts=10, gamma=0.1,
               sigma_act=0.1, seed=1)
invalid = 0
for episode in range(300):
    proposal = b.ask()  # proposal.actions: (R, N)
    outcomes = execute_on_robot(proposal.actions)  # (R, M)
    report = b.tell(outcomes)
    invalid += report.invalid
print(f"{len(b.prototypes)} prototypes, {invalid} failed rollouts ignored")
print("action for (1.2, 1.0):", b.predict([1.2, 1.0]))
