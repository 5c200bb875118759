"""What ``rlpr-lab lesson check`` finds in a lesson beyond its fields: the scene of every step
played through as a tab would (world, noise, policy, pose, carried from step to step), and
what a step promises on screen (``expect``) computed and compared.

A step's scene keeps whatever the earlier steps set and it leaves out (a :class:`Setup`
field left out keeps the tab's value). The check follows that: a new world or policy starts
a new episode somewhere random, and a step that plays moves the robot, so a later step that
promises something needs its own pose. At a step that promises something, psi_r is
computed at its pose in its world, with its noise, under the reading the tab learns under
(the policy's, for a demo policy, as the page does), and compared with ``expect``: the
regions lit and dark, the bits on and off, the regions "Explain bit" outlines. Under line
noise the holes are random, so such a promise cannot hold on every screen: it is a problem.

A step's question is checked the same way: the bits a "bits" question calls right must be
exactly the bits on at its pose; the action an "action" question calls right must be the one
greedy action of the step's demo policy there (a tie, a new learner's table of zeros, or
unreliable landmarks, whose scans are random, are problems).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.web.scene.explain import bit_regions
from app.web.scene.overlays import lit_regions
from app.web.session.setup import Noise
from app.web.teaching.lessons import Expect, Lesson, Question
from rlpr.evaluation import LoadedPolicy
from rlpr.kernels import rlpr_code
from rlpr.qlambda import q_values
from rlpr.qtable import find
from rlpr.readings import get_reading
from rlpr.regions import num_bits
from sim.arrays import world_arrays
from sim.config import ACTION_NAMES
from sim.placement import placeable
from sim.simulator import Simulator
from sim.world import World


@dataclass
class _Tab:
    """What a tab shows between steps, as far as the lesson says (None: not known)."""

    reading: str
    world: World | None = None
    noise: Noise | None = None
    variant: str | None = None
    pose: tuple[float, float, float] | None = None  # radians
    explain_bit: int | str | None = None
    policy: LoadedPolicy | None = None  # a demo policy (None: a new learner, or not known)


@dataclass
class _Probe:
    """psi_r at the step's pose, as the tab computes it."""

    simulator: Simulator
    code: int
    on: list[int]
    lit: set[str]
    at: str  # "at (x, y, heading) psi_r has bits [...], lights [...]"


def lesson_problems(lesson: Lesson, source: str, reading: str, data_dir: Path | None,
                    load_world: Any, demo_policy: Any, demo_reading: Any) -> list[str]:
    """Every problem of the lesson's scenes, one line each (see the module docstring).

    ``load_world(name, data_dir)``, ``demo_policy(name)`` (a loaded policy with ``variant``)
    and ``demo_reading(name)`` (its reading, or None) look the names up."""
    problems: list[str] = []
    loaded: dict[str, World | None] = {}
    tab = _Tab(reading)
    for k, step in enumerate(lesson.steps):
        scene, where = step.scene, f"{source}: steps[{k}].scene"
        if scene.world is not None:
            problems += _set_world(tab, scene.world, loaded, where, data_dir, load_world)
        if scene.noise is not None:
            tab.noise = scene.noise
        if scene.policy is not None:
            _set_policy(tab, scene.policy, scene.variant, demo_policy, demo_reading)
        if scene.explain_bit is not None:
            tab.explain_bit = scene.explain_bit
        if scene.pose is not None:
            tab.pose = scene.pose_radians()
            if tab.world is not None:
                problems += _pose_problems(tab.world, tab.reading, scene.pose, where)
        if not step.expect.empty:
            problems += _expect_problems(tab, step.expect, f"{source}: steps[{k}].expect")
        if step.question is not None and step.question.kind != "choice":
            problems += _question_problems(tab, step.question, f"{source}: steps[{k}].question")
        if scene.play:
            tab.pose = None  # it moves
    return problems


def _set_world(tab: _Tab, name: str, loaded: dict[str, World | None], where: str,
               data_dir: Path | None, load_world: Any) -> list[str]:
    from sim.loading import WorldError

    problems = []
    if name not in loaded:
        try:
            loaded[name] = load_world(name, data_dir)
        except WorldError as error:
            loaded[name] = None
            problems.append(f"{where}.world: {name!r} does not load: "
                            f"{str(error).splitlines()[0]}")
    world = loaded[name]
    if world is None or tab.world is None or world.name != tab.world.name:
        tab.pose = None  # another world: a new episode, somewhere
    tab.world = world
    return problems


def _set_policy(tab: _Tab, policy: str, variant: str | None, demo_policy: Any,
                demo_reading: Any) -> None:
    """A new learner keeps the tab's variant unless the step names one; a demo policy brings
    its own variant and reading. Either starts a new episode."""
    tab.policy = None
    if policy == "new":
        tab.variant = variant or tab.variant
    else:
        try:
            tab.policy = demo_policy(policy)
            tab.variant = tab.policy.variant
            tab.reading = demo_reading(policy) or tab.reading
        except (ValueError, OSError):
            tab.variant = None  # named wrong: check_references says so
    tab.pose = None


def _pose_problems(world: World, reading: str, pose: tuple[float, float, float],
                   where: str) -> list[str]:
    radius = get_reading(reading).sim().robot_radius
    x, y, _ = pose
    if placeable(world_arrays(world), radius, x, y):
        return []
    return [f"{where}.pose: expected a place in {world.name!r} where the robot ({radius:g} m) "
            f"fits, inside its bounds and clear of its walls, found ({x:g}, {y:g})"]


def _probe(tab: _Tab, where: str, what: str) -> tuple[_Probe | None, list[str]]:
    """psi_r at the tab's pose; or the problems that make it unknowable here."""
    unknown = [name for name, value in (("world", tab.world), ("noise", tab.noise),
                                        ("variant (or a demo policy)", tab.variant),
                                        ("pose", tab.pose)) if value is None]
    if unknown:
        return None, [f"{where}: cannot be checked: the {', '.join(unknown)} here is whatever "
                      "the tab had (an earlier step plays, starts a new episode or never sets "
                      "it): set it in this step"]
    assert tab.world is not None and tab.noise is not None and tab.pose is not None
    if tab.noise.rho is not None:
        return None, [f"{where}: {what} under line noise rho = {tab.noise.rho}, whose holes "
                      "are random: expected perfect lines (noise = {{}}) in this step"]
    values = get_reading(tab.reading)
    sim = values.sim(prolongation=tab.noise.prolongation, sigma=tab.noise.sigma)
    simulator = Simulator(tab.world, sim, 0)
    simulator.reset(tab.pose)
    split = tab.variant == "split"
    code = int(rlpr_code(simulator.buffers.lines, simulator.num_lines, split,
                         sim.robot_radius, values.near_depth))
    lit, _ = lit_regions(tab.variant, code)  # type: ignore[arg-type]
    on = [k for k in range(num_bits(tab.variant)) if code >> k & 1]  # type: ignore[arg-type]
    x, y, theta = tab.pose
    at = f"at ({x:g}, {y:g}, {math.degrees(theta):g} deg) psi_r has bits {on}, lights " \
         f"{sorted(lit, key=_region_order)}"
    return _Probe(simulator, code, on, set(lit), at), []


def _expect_problems(tab: _Tab, expect: Expect, where: str) -> list[str]:
    probe, problems = _probe(tab, where, "promised")
    if probe is None:
        return problems
    lit, on, at = probe.lit, probe.on, probe.at
    for field, wrong in (("lit", [r for r in expect.lit if r not in lit]),
                         ("dark", [r for r in expect.dark if r in lit]),
                         ("bits_on", [b for b in expect.bits_on if b not in on]),
                         ("bits_off", [b for b in expect.bits_off if b in on])):
        if wrong:
            problems.append(f"{where}.{field}: {wrong} do not hold: {at}")
    if expect.outlined:
        bit = tab.explain_bit
        shown = bit_regions(tab.variant, bit) if isinstance(bit, int) else ()  # type: ignore
        missing = [r for r in expect.outlined if r not in shown]
        if missing:
            problems.append(f"{where}.outlined: {missing} are not outlined: 'Explain bit' "
                            f"shows bit {bit}, which outlines {list(shown)}")
    return problems


def _question_problems(tab: _Tab, question: Question, where: str) -> list[str]:
    if question.kind == "action" and tab.policy is None:
        return [f"{where}: an 'action' question needs a demo policy (scene.policy in this or "
                "an earlier step): a new learner's Q values are all 0, every action ties"]
    probe, problems = _probe(tab, where, "answered")
    if probe is None:
        return problems
    if question.kind == "bits":
        if sorted(question.bits) != probe.on:
            return [f"{where}.answer: bits {sorted(question.bits)} are not the bits on: "
                    f"{probe.at}"]
        return []
    assert tab.policy is not None and tab.noise is not None
    if tab.noise.sigma < 1:
        return [f"{where}: answered under sigma = {tab.noise.sigma:g}, whose landmark scans "
                "are random: expected sigma = 1 in a step with an 'action' question"]
    policy, buffers = tab.policy, probe.simulator.buffers
    key = np.zeros(len(buffers.landmarks) + 1, np.int32)
    key[:-1] = buffers.landmarks
    key[-1] = probe.code
    q = np.zeros(policy.table.values.shape[1])
    q_values(policy.table, int(find(policy.table, key)), probe.code, policy.grlpr, q)
    best = [ACTION_NAMES[a] for a in np.flatnonzero(q == q.max())]
    values = ", ".join(f"{ACTION_NAMES[a]} {v:.3f}" for a, v in enumerate(q))
    if len(best) > 1:
        return [f"{where}.answer: no single greedy action: {' and '.join(best)} tie "
                f"(Q: {values}) {probe.at}"]
    if best[0] != question.answer:
        return [f"{where}.answer: {question.answer!r} is not the greedy action, "
                f"{best[0]!r} is (Q: {values}) {probe.at}"]
    return []


def _region_order(name: str) -> int:
    return int("".join(c for c in name if c.isdigit()) or 0) * 2 + name.endswith("b")
