"""Putting a :class:`~app.web.session.setup.Setup` on screen: the session's commands, in order, and
the panel's widgets following them (a demo, a lesson step).

The commands go to the session's queue in one go, so they apply in order before its next
step; :meth:`Stage.apply` returns once the last one has been applied. A setup with a new
policy or world cancels the session's background training (its table would replace the new
one when it ends). The widgets that
belong to the panel (noise sliders, speed, view checkboxes, "Explain bit", "Freeze noise")
are set from here too, so the panel shows what the setup chose.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Protocol

from app.web.panel.controller import SessionController, check_fits
from app.web.session.inbox import (
    AdoptPolicy,
    Command,
    FreezeNoise,
    Pause,
    Play,
    Reset,
    SetConfig,
    SetLearning,
    SetSpeed,
    SetTauPrime,
    SetWorld,
)
from app.web.session.learner import copy_table
from app.web.session.session_reading import policy_reading
from app.web.session.session_state import SessionState
from app.web.session.setup import NEW_LEARNER, Setup, Views
from repro.demo_policies import DEMOS_DIR, load_manifest
from rlpr.evaluation import LoadedPolicy, load_any_policy_with_meta
from rlpr.qtable import new_table
from rlpr.regions import Variant, num_bits
from sim.config import SimConfig

TIMEOUT = 30.0


@lru_cache(maxsize=16)
def _load(path: Path, stamp: float) -> tuple[LoadedPolicy, str | None]:
    loaded, meta = load_any_policy_with_meta(path)
    return loaded, policy_reading(meta)


def _demo_file(name: str, folder: Path) -> tuple[LoadedPolicy, str | None]:
    path = folder / load_manifest(folder).entry(name).file
    try:
        return _load(path, path.stat().st_mtime)
    except OSError as error:
        raise ValueError(f"{path}: {error.strerror}; run 'rlpr-lab demo build'") from None


def demo_policy(name: str, folder: Path = DEMOS_DIR) -> LoadedPolicy:
    """A shipped demo policy (read once per file; the caller gets its own table)."""
    loaded, _ = _demo_file(name, folder)
    return loaded._replace(table=copy_table(loaded.table))


def demo_policy_reading(name: str, folder: Path = DEMOS_DIR) -> str | None:
    """The reading a shipped demo policy was trained under (None: its file does not say)."""
    return _demo_file(name, folder)[1]


def demo_policy_names(folder: Path = DEMOS_DIR) -> list[str]:
    try:
        return [p.name for p in load_manifest(folder).policies]
    except ValueError:
        return []


class Reflects(Protocol):
    """The panel widgets a setup moves (implemented by the panels; any may be absent)."""

    def reflect_noise(self, sim: SimConfig) -> None: ...
    def reflect_speed(self, speed: float | None) -> None: ...
    def reflect_views(self, views: Views) -> None: ...
    def reflect_explore(self, explain_bit: int | str | None, freeze: bool | None,
                        hand_learning: bool | None) -> None: ...


class CompanionSlot(Protocol):
    def set_policy(self, name: str | None) -> None: ...


@dataclass
class Stage:
    """Applies setups to one session, its panel and its companion robot."""

    controller: SessionController
    panel: Reflects
    companion: CompanionSlot
    policies: Callable[[str], LoadedPolicy] = demo_policy
    readings: Callable[[str], str | None] = demo_policy_reading
    """The reading a policy of ``policies`` was trained under: adopting it switches the
    session to that reading (None: the session's own)."""

    def __post_init__(self) -> None:
        self._lock = threading.Lock()  # one setup at a time per session
        self.adopted: tuple[str, str] | None = None
        """(policy, label) of the last table a setup adopted: a demo policy's name or "new",
        and the session's label for it (its ``state.policy`` while that table is in use)."""

    def apply(self, setup: Setup, label: str) -> SessionState:
        """Apply ``setup`` (ValueError, nothing sent, when its world or policy cannot be
        used); returns the state after its last command. ``label`` names where the
        policy came from ("demo ...", "lesson ...")."""
        with self._lock:
            session = self.controller.session
            commands = self._commands(setup, session.state, label)
            if any(isinstance(c, AdoptPolicy | SetWorld) for c in commands):
                # a training still running would replace the new table when it ends
                self.controller.jobs.cancel_owner(session.id)
            futures = [session.send(command) for command in commands]
            self._reflect(setup, commands)
            state = futures[-1].result(TIMEOUT)  # applied in order: the last one is the state
        if setup.background_training:
            self.controller.train(setup.background_training)
        return state

    def _commands(self, setup: Setup, state: SessionState, label: str) -> list[Command]:
        """The session's commands for ``setup``, in the order they must apply."""
        world = self.controller.open_world(setup.world) if setup.world else None
        adopt = self._adopt(setup, state, label) if setup.policy else None
        if setup.companion not in (None, "none"):
            self.policies(str(setup.companion))  # a companion that cannot load fails here
        commands: list[Command] = [Pause()]
        if world is not None and world.name != state.world:
            commands.append(SetWorld(world))
        if setup.noise is not None:
            commands.append(SetConfig(state.sim.model_copy(update=setup.noise.model_dump())))
        if adopt is not None:
            commands.append(adopt)
        elif setup.learning is not None:
            commands.append(SetLearning(setup.learning))
        if setup.tau_prime is not None:
            commands.append(SetTauPrime(setup.tau_prime))
        if setup.pose is not None:  # (a new world or policy starts a new episode anyway)
            commands.append(Reset(setup.pose_radians()))
        if setup.freeze_noise is not None:
            commands.append(FreezeNoise(setup.freeze_noise))
        if setup.speed is not None:
            commands.append(SetSpeed(setup.speed_steps()))
        if setup.play:
            commands.append(Play())
        return commands

    def _reflect(self, setup: Setup, commands: list[Command]) -> None:
        """The panel's widgets and the companion follow the setup."""
        for command in commands:
            if isinstance(command, SetConfig):
                self.panel.reflect_noise(command.config)
            elif isinstance(command, SetSpeed):
                self.panel.reflect_speed(command.steps_per_second)
        if setup.views is not None:
            self.panel.reflect_views(setup.views)
        if setup.companion is not None:
            self.companion.set_policy(None if setup.companion == "none" else setup.companion)
        self.panel.reflect_explore(setup.explain_bit, setup.freeze_noise, setup.hand_learning)

    def _adopt(self, setup: Setup, state: SessionState, label: str) -> AdoptPolicy:
        if setup.policy == NEW_LEARNER:
            variant: Variant = setup.variant or state.variant  # type: ignore[assignment]
            grlpr = state.learn.grlpr if setup.grlpr is None else setup.grlpr
            sim = state.sim
            table = new_table(sim.num_rays + 1, sim.num_actions, 1 << num_bits(variant))
            self.adopted = (NEW_LEARNER, f"new learner ({label})")
            return AdoptPolicy(table, variant, grlpr, self.adopted[1], setup.learning)
        name = str(setup.policy)
        loaded = self.policies(name)
        check_fits(loaded, state.sim, f"demo policy {name!r}")
        self.adopted = (name, f"{name} ({label})")
        return AdoptPolicy(loaded.table, loaded.variant, loaded.grlpr,  # type: ignore[arg-type]
                           self.adopted[1], setup.learning, reading=self.readings(name))
