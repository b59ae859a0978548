"""What the binding costs per episode: a 10-joint planar arm written in NumPy against the
library's built-in arm, same settings (R = 10, H = 250), evaluation excluded.

    target/py-venv/bin/python crates/python/benches/overhead.py

The built-in arm runs in Rust (the GIL released). For the NumPy arm the plant's own time is
measured around each call and subtracted, so the difference is the binding's overhead: the
conversion of the R actions and outcomes, the Python call and the report. Both are timed in one
run, as medians over blocks of episodes after a warm-up.
"""

import statistics
import time

import numpy as np
import skill_babbling as sb

N, WARM_UP, BLOCK, BLOCKS = 10, 200, 100, 21
lower = np.r_[-0.3 * np.pi, np.zeros(N - 1)]
upper = np.r_[0.3 * np.pi, np.full(N - 1, 2 * np.pi / (N - 1))]
plant_seconds = 0.0


def arm(q):
    """Joint angles (R, N) rad -> hand positions (R, 2) m (links added base to tip)."""
    global plant_seconds
    start = time.perf_counter()
    phi = np.cumsum(q, axis=1)
    x = np.stack([np.cos(phi).sum(1), np.sin(phi).sum(1)], axis=1) / N
    plant_seconds += time.perf_counter() - start
    return x


def block(run, plant_time):
    """(Wall time − plant time) per episode of one block of episodes, microseconds."""
    global plant_seconds
    plant_seconds = 0.0
    start = time.perf_counter()
    run(BLOCK)
    wall = time.perf_counter() - start
    return (wall - (plant_seconds if plant_time else 0.0)) / BLOCK * 1e6


exp = sb.experiments.planar_arm(dof=N)
builtin = exp.babbler(seed=1)
y_ini = (lower + upper) / 2
numpy = sb.Babbler(y_ini, arm(y_ini[None])[0], rollouts=10, gamma=0.1, sigma_act=0.2,
                   bounds=(lower, upper), seed=1)
run_rust = lambda e: builtin.run(exp.plant, episodes=e)  # noqa: E731
run_numpy = lambda e: numpy.run(arm, episodes=e)  # noqa: E731
run_rust(WARM_UP)
run_numpy(WARM_UP)
# Blocks alternate, so that both babblers meet the same machine load and the same stage of
# learning (the episode's cost grows a little with the workspace model).
rust, python = [], []
for _ in range(BLOCKS):
    rust.append(block(run_rust, plant_time=False))
    python.append(block(run_numpy, plant_time=True))
rust_us, python_us = statistics.median(rust), statistics.median(python)
diff_us = statistics.median(p - r for p, r in zip(python, rust))

print(f"built-in arm (Rust plant):             {rust_us:7.1f} µs per episode")
print(f"NumPy arm, minus the plant's own time: {python_us:7.1f} µs per episode")
print(f"overhead of the binding (median of block differences): {diff_us:+.1f} µs per episode "
      f"(target: at most +15 µs)")
