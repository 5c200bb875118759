"""A live agent a person can move and drive by hand (the visualiser's "Explore by hand").

:class:`ExploringAgent` is a :class:`app.web.session.live_agent.LiveAgent` with three more things:

* :meth:`~ExploringAgent.place`: put the robot at a pose *within* the episode, observe there
  and choose the next action, without a learning step. The eligibility traces are cleared:
  no update may reach across a jump nobody drove.
* :meth:`~ExploringAgent.step` with ``action=``: the person's action instead of the
  agent's choice, as the simulator does it (noisy, collisions and the goal end the episode).
  ``learn=False`` (the default for a hand step) takes no update and clears the traces;
  ``learn=True`` is Watkins' Q(lambda) on the person's action: a non-greedy action cuts the
  traces first, as an exploratory one does.
* :meth:`~ExploringAgent.freeze_noise`: keep the noise of the current scan while the robot
  is placed (``sim.placement.FrozenNoise``); every step the robot takes draws new noise and
  the new scan is the one kept.
"""

from __future__ import annotations

import math

from app.web.session.live_agent import Burst, LiveAgent, StepInfo
from rlpr.qlambda import clear_traces, q_values
from sim.config import RUNNING, SimConfig
from sim.placement import FrozenNoise, Pose, freeze, placeable, sense_at


class ExploringAgent(LiveAgent):
    """A :class:`LiveAgent` that can also be placed and driven by hand."""

    _frozen: FrozenNoise | None = None

    # --- noise --------------------------------------------------------------------------
    @property
    def noise_frozen(self) -> bool:
        return self._frozen is not None

    def freeze_noise(self, on: bool) -> None:
        """Keep (True) or stop keeping (False) the noise of the current scan."""
        self._frozen = freeze(self.sim) if on else None

    def set_sim_config(self, sim: SimConfig) -> None:
        super().set_sim_config(sim)
        if self._frozen is not None:  # another noise level: keep the scan it draws next
            self._frozen = None
            self.place(tuple(float(v) for v in self.sim.pose))  # type: ignore[arg-type]
            self._frozen = freeze(self.sim)

    # --- placing ------------------------------------------------------------------------
    def place(self, pose: Pose) -> None:
        """Move the robot to ``pose`` (x, y, theta) in the current episode and observe there;
        an ended episode goes on from there. ValueError where the robot does not fit."""
        x, y, theta = (float(v) for v in pose)
        if not all(math.isfinite(v) for v in (x, y, theta)):
            raise ValueError(f"pose: expected three finite numbers, got {pose!r}")
        if not placeable(self.sim.arrays, self.sim.config.robot_radius, x, y):
            raise ValueError(f"pose ({x:.2f}, {y:.2f}): the robot would overlap a wall or "
                             "leave the world")
        if not self.episode_open:
            self.start_episode((x, y, theta))
            if self._frozen is not None:
                self._frozen = freeze(self.sim)
            return
        theta = math.atan2(math.sin(theta), math.cos(theta))
        sense_at(self.sim, (x, y, theta), self._frozen)
        self.sim.status = RUNNING
        clear_traces(self.traces)
        self._code = self._observe_key()
        self._row = self._row_of_key()
        q_values(self.table, self._row, self._code, self.learn.grlpr, self._q)
        self._action = self._choose(self._q)

    def turn(self, angle: float) -> None:
        """Turn the robot on the spot by ``angle`` (rad, counter-clockwise), no step."""
        x, y, theta = (float(v) for v in self.sim.pose)
        self.place((x, y, theta + angle))

    # --- stepping -----------------------------------------------------------------------
    def step(self, action: int | None = None, *, learn: bool | None = None) -> StepInfo:
        """One step: the agent's own choice (``action=None``, as :class:`LiveAgent`), or
        ``action`` as a person chose it; ``learn`` (default: the agent's mode for its own
        choice, off for a person's) says whether Q(lambda) updates."""
        if not self.episode_open:
            self.start_episode()
        if action is not None:
            if not 0 <= action < self.sim.config.num_actions:
                raise ValueError(f"action must be in 0..{self.sim.config.num_actions - 1}, "
                                 f"got {action}")
            learn = bool(learn)
            fine, coarse = self.current_q()
            q = fine + coarse
            if not learn or q[action] < q.max():
                clear_traces(self.traces)  # Watkins: no trace survives a non-greedy action
            self._action = action
        info = self._step_learning(learn)
        if self._frozen is not None:
            self._frozen = freeze(self.sim)
        return info

    def run(self, n: int) -> Burst:
        """:meth:`LiveAgent.run`; while the noise is frozen, one step (each step keeps the
        scan it draws, which the compiled burst does not do)."""
        if self._frozen is not None:
            return self._run_one()
        return super().run(n)

    def _step_learning(self, learn: bool | None) -> StepInfo:
        if learn is None or learn == self.learning:
            return super().step()
        mode = self.learning
        self.learning = learn
        try:
            info = super().step()
        finally:
            self.learning = mode
        if not learn:
            clear_traces(self.traces)
        return info
