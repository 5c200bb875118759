"""What a learning curve in the web app is held against (issue 30): the paper's level and the
five seeds our reproduction measured, for the setting a session runs (its reading and noise).

A class should see whether its run is on track. Two references, never one in place of the
other:

- **the paper's level** (:func:`paper_level`): the numbers its text states, as
  ``repro/experiments`` judges them: Fig. 5, 95 % test success after 40,000 episodes up to
  rho = 20 (``PAPER_SUCCESS``, criterion "mean >= 95 %"); Fig. 6, about two thirds at
  sigma = 60 % (criterion 66.7 %). The paper states no number for the other sigmas.
- **our five seeds** (:class:`Band`): ``rlpr-lab reproduce all --seeds 5`` under the same
  reading and noise, made into package data by :mod:`app.reference_data` (read once per
  process here). Per test block where the runs' curves are kept, else their final numbers.

Both are greedy test blocks (fixed starts) of GRLPR, Eq. (1) regions, in ``office``: a
session in another world gets no reference; another learner (tabular, another variant,
escape actions) gets one with a word on the difference.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from functools import cache, lru_cache
from importlib import resources
from typing import Any

import numpy as np

DATA_FILE = "reference_curves.json"  # in the app package (package data)
PAPER_RHO = 20  # "up to rho = 20 a success rate of 95% in tests can be reached" (Sect. 4.1)
PAPER_PROLONGATION = 0.1  # the reproduction's prolongations: 5 cm, 10 cm (half a hole)


@dataclass(frozen=True)
class Setting:
    """What of a session decides its reference: the reading, the world, the noise (matched)
    and the learner (told)."""

    reading: str
    world: str
    rho: int | None
    prolongation: float = 0.0  # m
    sigma: float = 1.0
    variant: str = "eq1"
    grlpr: bool = True
    escape_actions: bool = False

    def noise(self) -> str:
        """``perfect lines``, ``rho = 20, prolongation 5 cm``, ``sigma = 60 %`` ..."""
        parts = [] if self.rho is None else [f"rho = {self.rho}"]
        if self.prolongation:
            parts.append(f"prolongation {self.prolongation * 100:g} cm")
        if self.sigma != 1.0:
            parts.append(f"sigma = {self.sigma * 100:g} %")
        return ", ".join(parts) or "perfect lines"


@dataclass(frozen=True)
class PaperLevel:
    success: float
    text: str


FIG5 = PaperLevel(0.95, "Fig. 5, 95 % after 40,000 episodes")
FIG6 = PaperLevel(2 / 3, "Fig. 6, about two thirds after 40,000 episodes at sigma = 60 %")


def paper_level(setting: Setting) -> PaperLevel | None:
    """The level the paper states for ``setting``'s noise, None where it states none."""
    if setting.world != "office":
        return None
    lines_ok = setting.rho is None or setting.rho <= PAPER_RHO
    if setting.sigma == 1.0 and lines_ok and setting.prolongation <= PAPER_PROLONGATION:
        return FIG5
    if math.isclose(setting.sigma, 0.6) and setting.rho is None and not setting.prolongation:
        return FIG6
    return None


@dataclass(frozen=True, eq=False)
class Band:
    """The five seeds of one setting: final numbers, and test success per block if kept."""

    reading: str
    label: str  # the reproduction's series label, e.g. "rho = 20, prolongation 5 cm"
    experiment: str
    learner: Setting  # the runs' own setting (noise, world, learner)
    seeds: int
    episodes_total: int
    final_success: tuple[float, float, float]  # low, mean, high over seeds
    final_collision: tuple[float, float, float]
    episodes: np.ndarray  # (blocks,), empty when the curves are not kept
    low: np.ndarray  # success, moving mean of 10 blocks, min over seeds
    mean: np.ndarray
    high: np.ndarray

    @property
    def has_curve(self) -> bool:
        return self.episodes.size > 0

    def at(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(low, mean, high) at the episodes ``x`` of another curve, NaN (drawn as nothing)
        outside the measured episodes; between two test blocks linear."""
        if not self.has_curve:
            nan = np.full(x.shape, np.nan)
            return nan, nan, nan
        outside = (x < self.episodes[0]) | (x > self.episodes[-1])
        found = []
        for values in (self.low, self.mean, self.high):
            y = np.interp(x, self.episodes, values)
            y[outside] = np.nan
            found.append(y)
        return found[0], found[1], found[2]

    def matches(self, setting: Setting) -> bool:
        """Same reading, world and noise (the learner may differ)."""
        mine = self.learner
        return (self.reading == setting.reading and mine.world == setting.world
                and mine.rho == setting.rho
                and math.isclose(mine.prolongation, setting.prolongation, abs_tol=1e-6)
                and math.isclose(mine.sigma, setting.sigma, abs_tol=1e-6))


def _band(entry: dict[str, Any]) -> Band:
    def array(key: str) -> np.ndarray:
        return np.asarray(entry.get(key, []), dtype=np.float64)

    learner = Setting(entry["reading"], entry["world"], entry["rho"], entry["prolongation"],
                      entry["sigma"], entry["variant"], entry["grlpr"], entry["escape_actions"])
    return Band(entry["reading"], entry["label"], entry["experiment"], learner,
                len(entry["seeds"]), entry["episodes_total"], tuple(entry["final_success"]),
                tuple(entry["final_collision"]), array("episodes"), array("success_low"),
                array("success_mean"), array("success_high"))


@cache
def measured() -> tuple[Band, ...]:
    """Every setting the reproduction measured, read from the package data once per process."""
    text = resources.files("app").joinpath(DATA_FILE).read_text(encoding="utf-8")
    return tuple(_band(entry) for entry in json.loads(text)["bands"])


@dataclass(frozen=True)
class Reference:
    """What to draw behind one curve and the word under it."""

    band: Band | None  # None: nothing measured for the setting (or not comparable)
    paper: PaperLevel | None
    band_note: str
    paper_note: str

    @property
    def curve(self) -> Band | None:
        """The band if it can be drawn per episode (its curves are kept)."""
        return self.band if self.band is not None and self.band.has_curve else None

    @property
    def note(self) -> str:
        """The notes as sentences: ``Blue band: .... Dotted: ....``"""
        return " ".join(f"{part[0].upper()}{part[1:]}." for part in (self.band_note,
                                                                     self.paper_note) if part)

    def without_band(self, why: str) -> Reference:
        """The same with no band: the curve it would stand behind does not count episodes
        the way the runs did (``why`` says how)."""
        return replace(self, band=None, band_note=f"no 5-seed band: {why}")


def _differences(band: Band, setting: Setting) -> str:
    runs, mine = band.learner, setting
    told = []
    if runs.grlpr != mine.grlpr:
        told.append("GRLPR" if runs.grlpr else "tabular")
    if runs.variant != mine.variant:
        told.append(f"variant {runs.variant}")
    if runs.escape_actions != mine.escape_actions:
        told.append("escape actions" if runs.escape_actions else "no escape actions")
    return "" if not told else f" (they used {', '.join(told)}; this learner does not)"


def _band_note(band: Band, setting: Setting) -> str:
    where = f"our {band.seeds} seeds ({band.reading}, {band.label})"
    if band.has_curve:
        return (f"blue band: {where}, greedy test blocks, min-max and dashed mean of their "
                f"10-block moving means{_differences(band, setting)}")
    low, mean, high = band.final_success
    return (f"{where} ended at {low:.0%}-{high:.0%} test success (mean {mean:.0%}) after "
            f"{band.episodes_total:,} episodes; their curves are not kept, so no band"
            f"{_differences(band, setting)}")


def _measured_noises(reading: str, world: str) -> str:
    """The measured settings of ``reading`` in few words: ``perfect lines; rho = 1, 10, 20;
    prolongation 5, 10 cm at rho = 20; sigma = 95, 85, 60, 40, 20 %``."""
    runs = [band.learner for band in measured() if band.reading == reading
            and band.learner.world == world]
    lines = [s for s in runs if s.sigma == 1.0 and not s.prolongation]
    texts = ["perfect lines"] if any(s.rho is None for s in lines) else []
    if rhos := [str(s.rho) for s in lines if s.rho is not None]:
        texts.append(f"rho = {', '.join(rhos)}")
    for rho in sorted({s.rho for s in runs if s.prolongation}, key=str):
        cm = [f"{s.prolongation * 100:g}" for s in runs if s.prolongation and s.rho == rho]
        texts.append(f"prolongation {', '.join(cm)} cm at rho = {rho}")
    if sigmas := [f"{s.sigma * 100:g}" for s in runs if s.sigma != 1.0]:
        texts.append(f"sigma = {', '.join(sigmas)} %")
    return "; ".join(texts) or "nothing"


@lru_cache(maxsize=256)
def reference_for(setting: Setting) -> Reference:
    """The reference of ``setting``: the band of the same reading, world and noise, if
    measured, and the paper's level, if stated; the notes say which, or why none."""
    if setting.world != "office":
        return Reference(None, None, f"no reference for world {setting.world}: the paper "
                         "and our 5 seeds learned in office", "")
    band = next((b for b in measured() if b.matches(setting)), None)
    if band is None:
        band_note = (f"no 5-seed reference for {setting.noise()} under {setting.reading} "
                     f"(measured: {_measured_noises(setting.reading, setting.world)})")
    else:
        band_note = _band_note(band, setting)
    paper = paper_level(setting)
    paper_note = ("the paper states no number for this noise" if paper is None
                  else f"dotted: the paper's {paper.text}")
    return Reference(band, paper, band_note, paper_note)
