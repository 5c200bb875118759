"""Links that carry a scene: ``/?world=office&rho=10&pose=3,5,0&policy=office-grlpr&...``.

"Copy link" writes what a tab shows (world, reading, noise, policy, pose, views, the
explained bit, the lesson and its step) into a query string; opening it in a fresh tab of the
same server sets that scene up again. Every key is optional: what a link leaves out stays as
the tab has it, as in a lesson step (``/?lesson=1-regions&step=3`` opens a lesson's third
step from a slide). The keys:

======== =========================================================================
world    a world of the server (shipped, or the data folder's)
reading  a named reading (rlpr.readings); a new learner starts under it
rho      holes per 5 m, 0..40, or ``none`` (perfect lines); with ``prolong`` (m) and
         ``sigma`` (0..1): the noise, all three set together
tau      ``wall``: tau' by wall identity, a what-if, not the paper's; ``piece``: the paper's
policy   ``new`` (an empty learner: ``variant`` eq1 / split, ``grlpr`` 0 / 1) or a
         shipped demo policy
learning 1: learn mode, 0: greedy test mode
pose     ``x,y,heading``: m, m, degrees
views    the teaching views that are on: ``regions``, ``labels``, ``qmap``, ``traces``;
         ``qheading``: the Q map's heading in degrees
bit      the bit "Explain bit" shows, or ``off``
lesson   a lesson's file name; ``step``: its step, from 1
======== =========================================================================

:func:`read_link` checks the whole link before anything is applied and names every problem
(an unknown key, a value out of range, a world, policy or lesson this server does not have,
a pose outside the building): a bad or stale link leaves the tab as it was, with a message.
A policy that lives in one tab only (trained there, or loaded from a file) cannot travel in
a link: :func:`make_link` leaves it out and says so.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from urllib.parse import parse_qsl, urlencode, urlsplit

from pydantic import ValidationError

from app.errors import did_you_mean
from app.web.session.session_state import SessionState
from app.web.session.setup import NEW_LEARNER, Noise, Setup, Views

KEYS = ("world", "reading", "rho", "prolong", "sigma", "tau", "policy", "variant", "grlpr",
        "learning", "pose", "views", "qheading", "bit", "lesson", "step")
VIEW_NAMES = {"regions": "regions", "labels": "labels", "qmap": "q_map", "traces": "traces"}
MAX_LINK = 2000


class LinkError(ValueError):
    """A link that cannot be opened; ``problems`` has one line each."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        super().__init__("; ".join(problems))


@dataclass(frozen=True)
class SceneLink:
    """What a link asks for: a setup, a reading, a lesson and its step (0-based)."""

    setup: Setup
    reading: str | None = None
    lesson: str | None = None
    step: int = 0


@dataclass(frozen=True)
class Shown:
    """What a tab shows beyond its session's state, for :func:`make_link`."""

    views: Views
    explain_bit: int | str | None = None
    policy: str | None = None  # the demo policy (or "new") the tab's table came from, if one
    lesson: tuple[str, int] | None = None  # (name, step index)


def _number(value: float) -> str:
    return f"{value:.3f}".rstrip("0").rstrip(".") or "0"


def make_link(state: SessionState, shown: Shown, worlds: Iterable[str]
              ) -> tuple[str, list[str]]:
    """The query string (``?world=...``) of what the tab shows, and what could not go in."""
    notes = []
    query: dict[str, str] = {}
    if state.world in set(worlds):
        query["world"] = state.world
    else:
        notes.append(f"the world {state.world!r} is not saved on the server: the link keeps "
                     "the other tab's world (save it first)")
    query["reading"] = state.reading
    sim = state.sim
    query["rho"] = "none" if sim.rho is None else str(sim.rho)
    query["prolong"] = _number(sim.prolongation)
    query["sigma"] = _number(sim.sigma)
    if state.tau_prime != "piece":  # the paper's is what a fresh tab has
        query["tau"] = state.tau_prime
    if shown.policy == NEW_LEARNER:
        query |= {"policy": NEW_LEARNER, "variant": state.variant,
                  "grlpr": str(int(state.learn.grlpr))}
    elif shown.policy is not None:
        query["policy"] = shown.policy
    else:
        notes.append(f"the policy ({state.policy}) lives in this tab only: the link leaves "
                     "the other tab's policy as it is")
    query["learning"] = str(int(state.learning))
    x, y, theta = state.pose
    query["pose"] = ",".join(_number(v) for v in (x, y, math.degrees(theta)))
    views = shown.views
    query["views"] = ",".join(key for key, field in VIEW_NAMES.items()
                              if getattr(views, field)) or "none"
    query["qheading"] = _number(views.q_map_heading)
    if shown.explain_bit is not None:
        query["bit"] = str(shown.explain_bit)
    if shown.lesson is not None:
        query["lesson"], query["step"] = shown.lesson[0], str(shown.lesson[1] + 1)
    return "?" + urlencode(query, safe=","), notes


def _query(link: str) -> list[tuple[str, str]]:
    link = link.strip()
    if len(link) > MAX_LINK:
        raise LinkError([f"the link is longer than {MAX_LINK} characters"])
    query = urlsplit(link).query if "?" in link or "://" in link else link.lstrip("?")
    try:
        return parse_qsl(query, keep_blank_values=True, strict_parsing=bool(query),
                         max_num_fields=len(KEYS) * 2)
    except ValueError:
        raise LinkError([f"not a link of this page: expected ?key=value&..., found "
                         f"{link[:80]!r}"]) from None


def read_link(link: str, *, worlds: Iterable[str], policies: Iterable[str],
              readings: Iterable[str], lessons: Mapping[str, int]) -> SceneLink:
    """The scene a link asks for; :class:`LinkError` naming every problem otherwise.
    ``lessons``: the number of steps of each lesson, by name."""
    pairs = _query(link)
    problems: list[str] = []
    given: dict[str, str] = {}
    for key, value in pairs:
        if key not in KEYS:
            problems.append(f"{key!r}: not a key of a link{did_you_mean(key, KEYS)}; the "
                            f"keys: {', '.join(KEYS)}")
        elif key in given:
            problems.append(f"{key!r}: given twice")
        else:
            given[key] = value
    fields: dict[str, object] = {}
    _names(given, problems, worlds, policies, readings, lessons, fields)
    _values(given, problems, fields)
    if problems:
        raise LinkError(problems)
    try:
        setup = Setup.model_validate({k: v for k, v in fields.items()
                                      if k in Setup.model_fields})
    except ValidationError as error:  # named by the link's keys, not the setup's fields
        keys = {"explain_bit": "bit", "prolongation": "prolong", "q_map_heading": "qheading",
                "tau_prime": "tau"}
        raise LinkError([f"{keys.get(str(e['loc'][0]), e['loc'][0])}: "
                         f"{str(e['msg']).removeprefix('Value error, ')}"
                         for e in error.errors()]) from None
    step = int(fields.get("step", 1))  # type: ignore[call-overload]
    return SceneLink(setup, fields.get("reading"), fields.get("lesson"),  # type: ignore[arg-type]
                     step - 1)


def _names(given: dict[str, str], problems: list[str], worlds: Iterable[str],
           policies: Iterable[str], readings: Iterable[str], lessons: Mapping[str, int],
           fields: dict[str, object]) -> None:
    """world, reading, policy and lesson: names this server must have."""
    for key, known in (("world", list(worlds)), ("reading", list(readings)),
                       ("policy", [NEW_LEARNER, *policies]), ("lesson", list(lessons))):
        if key not in given:
            continue
        value = given[key]
        if value not in known:
            problems.append(f"{key} {value[:60]!r}: not on this server"
                            f"{did_you_mean(value, known)} (it has: {', '.join(known)})")
        else:
            fields[key] = value
    if "step" in given:
        lesson = given.get("lesson")
        steps = lessons.get(lesson or "")
        try:
            step = int(given["step"])
        except ValueError:
            step = 0
        if lesson is None:
            problems.append("step: only with 'lesson'")
        elif steps is not None and not 1 <= step <= steps:
            problems.append(f"step {given['step'][:20]!r}: lesson {lesson!r} has steps 1 to "
                            f"{steps}")
        else:
            fields["step"] = step


def _flag(key: str, value: str, problems: list[str]) -> bool | None:
    if value in ("0", "1"):
        return value == "1"
    problems.append(f"{key}: expected 0 or 1, found {value[:20]!r}")
    return None


def _float(key: str, value: str, problems: list[str]) -> float | None:
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not math.isfinite(number):
        problems.append(f"{key}: expected a number, found {value[:20]!r}")
        return None
    return number


def _values(given: dict[str, str], problems: list[str], fields: dict[str, object]) -> None:
    """The keys with values: noise, flags, pose, views, bit."""
    _noise(given, problems, fields)
    for key in ("grlpr", "learning"):
        if key in given:
            fields[key] = _flag(key, given[key], problems)
    if "variant" in given:
        fields["variant"] = given["variant"]
    if "tau" in given:
        fields["tau_prime"] = given["tau"]
    if "pose" in given:
        parts = given["pose"].split(",")
        values = [_float("pose", part, problems) for part in parts] if len(parts) == 3 else []
        if len(parts) != 3:
            problems.append(f"pose: expected x,y,heading (m, m, degrees), found "
                            f"{given['pose'][:40]!r}")
        elif all(v is not None for v in values):
            fields["pose"] = tuple(values)
    _views(given, problems, fields)
    if "bit" in given:
        bit = given["bit"]
        fields["explain_bit"] = int(bit) if bit.isdigit() else bit


def _noise(given: dict[str, str], problems: list[str], fields: dict[str, object]) -> None:
    """rho, prolong and sigma: set together (what a link leaves out is the default)."""
    if {"rho", "prolong", "sigma"} & set(given):
        before = len(problems)
        noise: dict[str, object] = {}
        rho = given.get("rho", "none")
        if rho != "none":
            if not rho.isdigit():
                problems.append(f"rho: expected 0..40 or none, found {rho[:20]!r}")
            noise["rho"] = int(rho) if rho.isdigit() else None
        for key, field in (("prolong", "prolongation"), ("sigma", "sigma")):
            if key in given:
                noise[field] = _float(key, given[key], problems)
        try:
            if len(problems) == before:
                fields["noise"] = Noise.model_validate(noise)
        except ValidationError as error:
            problems += [f"{e['loc'][0]}: {e['msg']}, found {e.get('input')!r}"
                         .replace("prolongation:", "prolong:") for e in error.errors()]


def _views(given: dict[str, str], problems: list[str], fields: dict[str, object]) -> None:
    if "views" not in given and "qheading" not in given:
        return
    names = [] if given.get("views", "none") == "none" else given["views"].split(",")
    wrong = [name for name in names if name not in VIEW_NAMES]
    if wrong:
        problems.append(f"views: {', '.join(map(repr, wrong))} not a view (the views: "
                        f"{', '.join(VIEW_NAMES)}, or none)")
    heading = _float("qheading", given.get("qheading", "90"), problems)
    views: dict[str, object] = {field: key in names for key, field in VIEW_NAMES.items()}
    fields["views"] = Views.model_validate(views | {"q_map_heading": heading or 0.0}) \
        if heading is not None and -180 <= heading <= 180 and not wrong else None
    if heading is not None and not -180 <= heading <= 180:
        problems.append(f"qheading: expected -180..180 degrees, found {heading:g}")
