"""Gymnasium environments of the Slider twin: ``SliderEnv`` (registered as
``SliderTwin-v0``) and ``SliderVecEnv`` (N twins stepped in Rust in one call).

Observation (12,), float64, world frame: ``[e_x m, e_y m, e_theta rad, ed_x m/s,
ed_y m/s, ed_theta rad/s, b_x m, b_y m, b_theta rad, bd_x m/s, bd_y m/s, bd_theta rad/s]``:
the measured errors and rate errors at the next control tick and the prescribed bounds
(Eq. 6) then.

Action: ``action="wrench"``: the world wrench ``[f_x N, f_y N, tau_z N m]`` (3,), bounded
by the allocator's wrench capacity (``min(F_x, F_y)`` on both world axes, so it holds at
any heading; beyond what the thrusters give, allocation saturates); or
``action="duties"``: eight thrust duties in [0, 1] (thrust ``d_l T_max``, allocation
bypassed, still through the PWM).

Reward per tick, computed from the observation after the tick:

    r = -(1/3) sum_i (e_i / b_i)^2  -  w_dv * dV  -  w_viol * n_viol

with ``dV = sum_l T_l * dt / m`` (m/s) the delta-V the thrusters spent in the tick
(delivered thrusts, total mass), ``n_viol`` the number of pose errors at or beyond their
bound (0..3), ``w_dv = delta_v_weight`` (default 1) and ``w_viol = violation_penalty``
(default 1).

Termination: when ``terminate_on_violation`` is set (default off), as soon as a pose error
reaches its bound. Truncation: at the scenario's ``duration_s``.

``reset(seed=s)`` rebuilds the twin with the scenario's ``seed`` set to ``s`` (the motion
capture's noise, jitter and drops, the disturbances); ``reset()`` without a seed uses the
scenario's own. Same seed and actions, same observations and rewards, bit for bit.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import OBS_LEN, Scenario, VecEnv

__all__ = ["SliderEnv", "SliderVecEnv", "ENV_ID"]

ENV_ID = "SliderTwin-v0"


def _scenario(scenario) -> Scenario:
    if scenario is None:
        return Scenario.builtin("hold_noload")
    if isinstance(scenario, Scenario):
        return scenario
    return Scenario.load(str(scenario))


def _spaces(core: VecEnv):
    low, high = core.action_bounds()
    action = spaces.Box(np.array(low), np.array(high), dtype=np.float64)
    obs = spaces.Box(-np.inf, np.inf, shape=(OBS_LEN,), dtype=np.float64)
    return obs, action


class SliderEnv(gym.Env):
    """One twin as a Gymnasium environment (see the module docstring).

    ``scenario``: a :class:`Scenario`, a path, or None for the built-in ``hold_noload``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario=None,
        action: str = "wrench",
        delta_v_weight: float = 1.0,
        violation_penalty: float = 1.0,
        terminate_on_violation: bool = False,
        render_mode=None,
    ):
        self.scenario = _scenario(scenario)
        self._core = VecEnv(
            self.scenario,
            1,
            action,
            delta_v_weight,
            violation_penalty,
            terminate_on_violation,
            1,
        )
        self.observation_space, self.action_space = _spaces(self._core)
        self.render_mode = render_mode

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs = self._core.reset(None if seed is None else [seed])
        return obs[0], {}

    def step(self, action):
        obs, r, te, tr = self._core.step(action)
        return obs[0], float(r[0]), bool(te[0]), bool(tr[0]), {}


class SliderVecEnv(gym.vector.VectorEnv):
    """``num_envs`` twins of one scenario stepped in Rust in one call (the GIL released,
    a rayon pool of ``threads`` threads, all cores when None). Bit for bit the same as
    ``num_envs`` :class:`SliderEnv` given the same seeds and actions.

    No autoreset (``autoreset_mode`` DISABLED): reset finished twins with
    ``reset(options={"reset_mask": mask})``; stepping a finished twin raises.
    """

    metadata = {"autoreset_mode": gym.vector.AutoresetMode.DISABLED}

    def __init__(
        self,
        scenario=None,
        num_envs: int = 1,
        action: str = "wrench",
        delta_v_weight: float = 1.0,
        violation_penalty: float = 1.0,
        terminate_on_violation: bool = False,
        threads: int | None = None,
    ):
        self.scenario = _scenario(scenario)
        self.num_envs = num_envs
        self._core = VecEnv(
            self.scenario,
            num_envs,
            action,
            delta_v_weight,
            violation_penalty,
            terminate_on_violation,
            threads,
        )
        self.single_observation_space, self.single_action_space = _spaces(self._core)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, num_envs
        )
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        n = self.num_envs
        if isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        elif seed is None:
            seeds = None
        else:
            seeds = list(seed)
        indices = None
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            indices = [int(i) for i in np.flatnonzero(mask)]
            if seeds is not None:
                seeds = [seeds[i] for i in indices]
        obs = self._core.reset(seeds, indices)
        return obs, {}

    def step(self, actions):
        obs, r, te, tr = self._core.step(actions)
        return obs, r, te, tr, {}


def _register() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="slider_twin.gym:SliderEnv")


_register()
