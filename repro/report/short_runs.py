"""The causes of differences in a report whose runs are shorter than the paper's.

At ``--quick`` (2,000 episodes, 1/20 of the paper's 40,000) a gap to the paper's numbers is
first of all the short training, whatever the claim: a perfect-lines result 10 points short
is not line noise. So at a scale shorter than the paper's every difference gets the cause of
its scale, measured from the runs' own learning curves (``measured.curve_ends``) where they
say the runs were still learning when they stopped, and named as the scale where they do not.
"""

from __future__ import annotations

import re

from repro.data import Stat
from repro.plans import FULL
from repro.report.measured import Diagnostics

Cause = tuple[str, str]

STILL_RISING = 0.02
"""[choice] A run is still learning when its test success over the last quarter of training is
this much above the quarter before, or its collision rate this much below, mean over seeds
(``measured.END_SHARE``). A run that does neither is "not improving", which at a short scale
need not mean it has learnt all it will (a tabular source at 0 % success has not begun)."""


def perfect_lines_only(what: str) -> bool:
    """A claim about perfect lines alone (no line noise named in it)."""
    return "perfect lines" in what and "rho =" not in what


def _named(label: str, what: str) -> bool:
    """``label`` occurs in ``what`` as a whole (``rho = 1`` is not in ``rho = 10``)."""
    return re.search(rf"(?<![\w.]){re.escape(label)}(?![\w.])", what) is not None


def _scale_text(d: Diagnostics, evaluations: bool = False) -> str:
    """The report's scale in a sentence (with its wander evaluations if ``evaluations``)."""
    s = d.scale
    runs = (f" and wander evaluations of {s.eval_runs} runs x {s.eval_steps} steps (full: "
            f"{FULL.eval_runs} x {FULL.eval_steps:,})" if evaluations else "")
    return (f"This report is at {s.name} scale: {s.episodes:,} training episodes per run, "
            f"{s.episodes / FULL.episodes:.0%} of the paper's {FULL.episodes:,}{runs}. ")


def _gain(ends: dict[str, tuple[Stat, Stat]]) -> float:
    """How much one run's curves improved over their last quarter, mean over seeds: the rise
    of test success or the fall of the collision rate, whichever is larger."""
    (s0, s1), (c0, c1) = ends["success"], ends["collision"]
    return max(s1.mean - s0.mean, c0.mean - c1.mean) if s0.count else float("nan")


def _curves_text(experiment: str, d: Diagnostics) -> str:
    """The runs still learning and the others, with their curves' last two quarters."""
    ends = d.curve_ends.get(experiment, {})
    shown = {label: f"{label} success {e['success'][0].mean:.0%} -> {e['success'][1].mean:.0%}"
             f", collisions {e['collision'][0].mean:.0%} -> {e['collision'][1].mean:.0%}"
             for label, e in ends.items() if e["success"][0].count}
    if not shown:
        return f"No learning curve of {experiment} is in this folder."
    rising = [text for label, text in shown.items() if _gain(ends[label]) >= STILL_RISING]
    flat = [text for label, text in shown.items() if _gain(ends[label]) < STILL_RISING]
    parts = [f"still learning: {'; '.join(rising)}"] if rising else []
    parts += [f"not improving: {'; '.join(flat)}"] if flat else []
    return (f"The test blocks of the runs of {experiment} over the last quarter of training "
            f"against the quarter before (mean over seeds): {'; and '.join(parts)}.")


def still_learning(experiment: str, what: str, d: Diagnostics) -> Cause | None:
    """The runs the claim names (else all of ``experiment``'s) were still learning when they
    stopped, by their own curves; None if none of them was."""
    ends = d.curve_ends.get(experiment, {})
    named = [label for label in ends if _named(label, what)] or list(ends)
    if not any(_gain(ends[label]) >= STILL_RISING for label in named):
        return None
    full = d.scale.episodes >= FULL.episodes
    lead = (f"The paper's {FULL.episodes:,} episodes were not enough here. " if full else
            _scale_text(d))
    why = "" if full else " The gap to the paper is first of all the short training."
    return f"still learning: {experiment}", lead + _curves_text(experiment, d) + why


def short_training(experiment: str, what: str, d: Diagnostics) -> Cause:
    """At a scale shorter than the paper's: still learning if the curves say so, else the
    scale named as what it is, without a cause of another scale."""
    found = still_learning(experiment, what, d)
    if found is not None:
        return found
    return (f"{d.scale.name} scale: {experiment}",
            _scale_text(d, evaluations=True) + _curves_text(experiment, d) +
            " So the short training is not shown to be the cause of this claim's gap, and no "
            "other measurement is made for it at this scale; the full-scale report is the one "
            "to judge the paper by.")
