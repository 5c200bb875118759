"""How the session thread carries out a command of its inbox (:mod:`app.web.session.inbox`).

:class:`SessionCommands` is the part of :class:`~app.web.session.session.Session` that applies
each command between two steps: play, pause, step and reset; speed and views; the simulator's
and learner's settings and the reading; learn or test mode, variant, world; an adopted policy;
exploring by hand. A new reading, variant or policy makes a new learner
(:meth:`SessionCommands._replace_learner`).
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable
from typing import Any

from app.web.session.inbox import (
    AdoptPolicy,
    Call,
    Command,
    Drive,
    FreezeNoise,
    Pause,
    Place,
    Play,
    Reset,
    SetConfig,
    SetLearnConfig,
    SetLearning,
    SetReading,
    SetSpeed,
    SetTauPrime,
    SetVariant,
    SetView,
    SetWorld,
    Step,
    Turn,
)
from app.web.session.learner import Learner
from app.web.session.qmap import QMap
from app.web.session.session_reading import learn_under, sim_under
from app.web.session.world_view import WorldView
from rlpr.qlambda import LearnConfig
from rlpr.readings import get_reading
from rlpr.regions import Variant

log = logging.getLogger("app.web.session.session")  # the session's log, whichever part writes


class SessionCommands:
    """The command handling of a session (a part of :class:`~app.web.session.session.Session`,
    run in its thread)."""

    # what it uses of the session (set in Session.__init__, or its methods)
    id: str
    _learner: Learner
    _seed: int
    _playing: bool
    _speed: float | None
    _view: SetView
    _map: QMap | None
    _reading_note: str
    _on_reading_change: Callable[[str], object] | None
    _restart_clock: Callable[[], None]
    _advance: Callable[[int | None, bool | None], None]
    _advance_many: Callable[[int], None]
    _new_episode: Callable[..., None]

    def _execute(self, command: Command) -> None:
        match command:
            case Play():
                self._playing = True
                self._restart_clock()
            case Pause():
                self._playing = False
            case Step(count=count):
                self._advance_many(count)
            case Reset(pose=pose):
                self._new_episode(pose)
            case SetSpeed(steps_per_second=speed):
                self._speed = None if speed is None else max(0.1, float(speed))
                self._restart_clock()
            case SetView():
                if command.q_map and not self._view.q_map:
                    self._map = None  # the view was off: draw it anew
                self._view = command
            case Call(fn=fn, result=result):
                result.set_result(fn(self._learner))
            case _:
                self._execute_learner(command)

    def _execute_learner(self, command: Command) -> None:
        agent = self._learner.agent
        reading = get_reading(self._learner.reading)
        match command:
            case SetConfig(config=config):
                agent.set_sim_config(sim_under(reading, config))
            case SetLearnConfig(config=learn):
                agent.set_learn_config(learn_under(reading, learn))
            case SetReading(reading=name):
                if name != self._learner.reading:
                    get_reading(name)  # ValueError naming the known ones
                    self._replace_learner(self._learner.world, self._learner.variant, None,
                                          f"new learner (reading {name})", reading=name,
                                          keep_pose=True)
                    self._changed_reading(name, "learning restarted")
            case SetLearning(learning=learning):
                agent.learning = learning
            case SetVariant(variant=variant):
                if variant != self._learner.variant:
                    self._replace_learner(self._learner.world, variant, None, "new learner")
            case SetWorld(world=world):
                self._replace_learner(world, self._learner.variant, agent.table,
                                      self._learner.label)
            case AdoptPolicy():
                self._adopt(command)
            case SetTauPrime(mode=mode):
                agent.set_tau_prime(mode)
            case Place() | Turn() | Drive() | FreezeNoise():
                self._by_hand(command)

    def _by_hand(self, command: Place | Turn | Drive | FreezeNoise) -> None:
        """Explore by hand (app.web.session.exploring_agent): place, turn, drive, freeze the
        noise."""
        learner = self._learner
        match command:
            case Place(pose=pose):
                learner.place(pose)
            case Turn(angle=angle):
                x, y, theta = learner.pose
                learner.place((x, y, theta + angle))
            case Drive(action=action, learn=learn):
                self._advance(action, learn)
            case FreezeNoise(on=on):
                learner.agent.freeze_noise(on)

    def _replace_learner(self, world: WorldView, variant: Variant, table: Any, label: str, *,
                         reading: str | None = None, learn: LearnConfig | None = None,
                         learning: bool | None = None, keep_pose: bool = False) -> None:
        """A new learner (``table``, or an empty one) in ``world`` under ``reading`` (default:
        the session's), with the session's noise and learn/test mode (or ``learning``); a new
        episode, from where the robot is if ``keep_pose`` and it fits there."""
        previous = self._learner
        old = previous.agent
        name = reading or previous.reading
        chosen = get_reading(name)
        self._seed += 1000
        self._learner = Learner.create(world, sim_under(chosen, old.sim.config),
                                       learn_under(chosen, learn or old.learn), variant=variant,
                                       seed=self._seed, table=table, label=label, reading=name)
        agent = self._learner.agent
        agent.learning = old.learning if learning is None else learning
        agent.set_tau_prime(old.tau_prime)  # the what-if is the session's, like the noise
        # the episodes are the table's: a learner that keeps its table (another world) goes on
        # counting, a new or adopted one starts at 1, as its tallies and live curve do
        agent.episode = old.episode if table is old.table else 0
        self._new_episode()
        if keep_pose:
            with contextlib.suppress(ValueError):  # where it no longer fits: a random start
                self._learner.place(previous.pose)
        agent.freeze_noise(old.noise_frozen)  # keeps "Freeze noise" true

    def _adopt(self, command: AdoptPolicy) -> None:
        old = self._learner
        switch = command.reading is not None and command.reading != old.reading
        self._replace_learner(old.world, command.variant, command.table, command.label,
                              reading=command.reading,
                              learn=old.agent.learn.model_copy(update={"grlpr": command.grlpr}),
                              learning=command.learning)
        if switch:
            self._changed_reading(self._learner.reading, f"{command.label} was trained under it")

    def _changed_reading(self, name: str, why: str) -> None:
        self._reading_note = f"reading changed to {name}: {why}"
        log.info("session %s: %s", self.id, self._reading_note)
        if self._on_reading_change is not None:
            self._on_reading_change(name)
