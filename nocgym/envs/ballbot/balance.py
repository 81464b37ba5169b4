"""Balance: hold the start against pushes, the thesis's fixed go-to task under disturbance."""

from __future__ import annotations

from nocgym.envs.ballbot.goal import GoalTask


class Balance(GoalTask):
    """Stay at the start while the profile's pushes try to move the robot away.

    Thesis Paper I's fixed go-to task under disturbance: the goal is the start (the
    origin, yaw 0) for the whole episode. Observation, rewards, metrics and arguments
    are ``GoalTask``'s.

    ## Episode end and outcome
    Truncated after 20 s (``duration``, also the registered step limit). Success: no
    fall and within ``goal_radius`` (0.2 m) of the goal at the end, else
    ``failure="far_from_goal"``. The task error is ``tracking_rmse`` [m].

    ## Learning
    The shipped PPO policies train on this reward with ``position_weight=4`` and
    ``yaw_weight=1`` (``reward_weights`` in ``nocgym/rl/hyperparams/ppo.toml``): at the
    default weights they balanced but settled 0.2-0.8 m off, having turned away from
    their heading, where the wheels no longer push along the error they observe.
    """

    name = "balance"
    duration = 20.0
