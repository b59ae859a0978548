"""MuJoCo plants for skill babbling (needs ``mujoco`` and ``gymnasium[mujoco]``).

:mod:`skill_babbling.mujoco.pusher`: reaching and pushing with gymnasium's Pusher-v5 arm,
the model read from the installed gymnasium package.
"""

from .pusher import (  # noqa: F401
    PusherPush,
    PusherReach,
    arm_bounds,
    benchmark_backends,
    load_model,
    model_path,
    push_demonstration,
    push_test_set,
    reach_demonstration,
    reach_test_set,
)

__all__ = [
    "PusherReach",
    "PusherPush",
    "arm_bounds",
    "benchmark_backends",
    "load_model",
    "model_path",
    "push_demonstration",
    "push_test_set",
    "reach_demonstration",
    "reach_test_set",
]
