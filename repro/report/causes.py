"""Why our numbers differ from the paper's: the causes in REPORT.md, from measurements.

The report's table says *what* differs; this module says *why*, and every number it quotes is
measured when the report is made (:mod:`.measured`), never typed in. A cause whose measured
condition does not hold is not given: the difference is then marked "not analysed" rather
than explained by a stale text. A possible reason that no measurement here checks is labelled
as such.

Causes follow the report's scale: runs shorter than the paper's 40,000 episodes (``--quick``)
are first of all short, so there every difference gets the cause of its scale, measured from
the runs' own learning curves where they say the runs were still learning when they stopped.
A claim about perfect lines never gets a line-noise cause.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable

import numpy as np

from repro.data import Stat
from repro.diagnostics import hole_cover
from repro.experiment_worlds import OFFICE_LIKE, SOURCE_WORLD, STRESS_WORLD
from repro.experiments.conf import PAPER_CONF
from repro.experiments.eq5_cause import LOSS_SAMPLES, TARGET_RHO, loss_text
from repro.experiments.fig6 import PAPER_SIXTY, SIXTY_TOLERANCE
from repro.experiments.fig6_cause import (
    BUDGET_METRES,
    NO_LANDMARKS,
    SHORT,
    SIXTY,
    SIXTY_SIGMA,
)
from repro.plans import FULL
from repro.report.measured import SAMPLES, Diagnostics
from repro.report.short_runs import perfect_lines_only, short_training, still_learning
from rlpr.readings import Reading

Cause = tuple[str, str]  # (short name shared by the claims it explains, explanation)
NOT_ANALYSED = ("not analysed", "No measurement of this report explains this difference; the "
                "numbers are in the table.")


def _pct(x: float) -> str:
    return f"{x:.0%}"


CONFOUND_SHARE = 0.5
"""[choice] Conf's correlation with collisions is the checkpoint's when, compared within one
checkpoint, world and target noise, at most this share of it is left."""


def cause(experiment: str, what: str, d: Diagnostics) -> Cause:
    """The cause of one difference under the report's first reading, at the report's scale."""
    if d.scale.episodes < FULL.episodes:
        return short_training(experiment, what, d)
    if experiment in ("fig5", "fig5-prolong") and perfect_lines_only(what):
        return still_learning(experiment, what, d) or NOT_ANALYSED
    handlers: dict[str, Callable[[str, Diagnostics], Cause]] = {
        "fig5": _line_noise, "fig5-prolong": _line_noise, "fig6": _fig6, "fig7": _fig7,
        "fig8": _fig8, "eq5-office": _eq5_office, "conf": _conf}
    handler = handlers.get(experiment)
    return NOT_ANALYSED if handler is None else handler(what, d)


# --- Section 4: learning under noise ------------------------------------------------------------


def noise_model(reading: Reading) -> str:
    """The reading's noise model in words (its values, not measurements)."""
    if reading.hole_count == "proportional":
        holes = ("k in {0..rho+1} holes of 20 cm per 5 m of wall (the reading that gives the "
                 f"paper's average of (rho+1)/2+1 pieces per 5 m: {21 / 2 * 0.2:.1f} m of every "
                 "5 m of wall are holes at rho = 20)")
    else:
        holes = "k in {0..rho+1} holes of 20 cm per wall, whatever its length"
    placed = ("placed independently (they may overlap)" if reading.hole_placement ==
              "independent" else "kept apart")
    lines = ("collinear walls joined end to end are one line" if reading.merge_collinear else
             "every wall is a line of its own")
    return f"{holes}, {placed}; {lines}"


def _line_noise(what: str, d: Diagnostics) -> Cause:
    r = d.reliability
    flips = r["rho = 20"].bit_flip
    tau_prime = float(np.mean([v for k, v in flips.items() if k.startswith("tau'")]))
    where = f"Measured in {SOURCE_WORLD} at {r['rho = 20'].samples} random poses"
    if "collisions" in what:
        near = float(np.mean([v for k, v in flips.items() if k.startswith("tau(")]))
        return ("line noise flips near bits too",
                f"A flipped near bit or tau' bit shows free space where there is a wall, more "
                f"often the more holes. {where}: at rho = 20 a near bit (tau(R9..R13)) flips "
                f"in {_pct(near)} of the observations, a tau' bit in {_pct(tau_prime)}.")
    growth = ("" if d.table_growth is None else
              f" Each flip is another observation: the GRLPR table at rho = 20 ends with "
              f"{d.table_growth:.1f} times the observations of the perfect-lines one (fig5), "
              "so the same episodes have more to learn.")
    return ("line noise flips psi_r",
            "Line noise changes the observation far more often than the paper expects "
            "(\"tau' delivers a wrong result only if the hole is exactly at one of the region "
            f"boundaries\").{_loss_sentence(d)} Under `{d.reading_name}`: "
            f"{noise_model(d.reading)}. {where}: psi_r "
            f"equals the noise-free psi_r in {_pct(r['rho = 1'].same_psi_r)} of the "
            f"observations at rho = 1, {_pct(r['rho = 10'].same_psi_r)} at rho = 10 and "
            f"{_pct(r['rho = 20'].same_psi_r)} at rho = 20 (tau' bits flip in "
            f"{_pct(tau_prime)}); prolongation restores {_pct(r['rho = 20 + 5 cm'].same_psi_r)} "
            f"with 5 cm (it narrows a 20 cm hole to 10 cm but closes none) and "
            f"{_pct(r['rho = 20 + 10 cm'].same_psi_r)} with 10 cm (every hole closes; the "
            "relocated end points remain)." + growth)


def _cover_text(d: Diagnostics, rho: int) -> str:
    """``22 %``: the share of wall the reading's holes cover at ``rho``, or "" if no formula."""
    cover = hole_cover(d.reading.sim(rho=rho))
    return "" if cover is None else _pct(cover)


def _loss_sentence(d: Diagnostics) -> str:
    """The paper's mechanism at the frequency measured here (eq5-cause's Monte Carlo)."""
    at10 = d.tau_prime_losses.get(10)
    if not at10:
        return ""
    cover = _cover_text(d, 10)
    formula = f" (the share of wall the holes cover: {cover})" if cover else ""
    return (" A set tau' bit does turn off exactly when a hole covers the point where its one "
            "piece crosses the border, but that is not rare: at rho = 10 holes turn off "
            f"{loss_text(at10)} of the set tau' bits{formula}.")


def _out_of_order(stats: dict[str, Stat]) -> list[tuple[str, str]]:
    """Adjacent labels (higher sigma first) whose means rise by more than 2 points."""
    labels = list(stats)
    return [(a, b) for a, b in itertools.pairwise(labels)
            if stats[b].mean > stats[a].mean + 0.02]


def _fig6(what: str, d: Diagnostics) -> Cause:
    if "collisions" in what and d.fig6_collisions:
        label, worst = max(d.fig6_collisions.items(), key=lambda kv: kv[1].mean)
        name = "collisions near the criterion" if worst.mean <= 0.10 else "collisions at low sigma"
        return (name, f"The highest mean final collision rate is {worst.pct()} at {label} "
                "against the criterion of 5 %; the paper gives no number (\"more or less "
                "negligible\"). A possible reason, not measured here: unreliable landmarks "
                "dilute the fine tiling, so the coarse tile carries more of the decisions, "
                "including near walls.")
    if "sigma = 60 %" in what and "test success" in what:
        return _psi_r_alone(d)
    pairs = _out_of_order(d.fig6_success)
    if "falls" not in what or not pairs:
        return NOT_ANALYSED
    s = d.fig6_success
    overlap = all(s[a].count > 1 and s[b].low <= s[a].high for a, b in pairs)
    shown = "; ".join(f"{b} {s[b].pct()} above {a} {s[a].pct()}" for a, b in pairs)
    guess = (" A possible reason, not measured here: at low sigma most scans report no "
             "landmark, so fewer landmark vectors exist and GRLPR's fine tiling is less diluted.")
    if overlap:
        return ("seed spread at low sigma", f"Not resolved by {s[pairs[0][0]].count} seeds: "
                f"{shown}, and their seed ranges overlap." + guess)
    return ("sigma order not explained", f"{shown}, beyond the seed ranges (or with a single "
            "seed, whose spread is unknown)." + guess)


def _psi_r_alone(d: Diagnostics) -> Cause:
    """sigma = 60 % too successful, if fig6-cause measured psi_r alone at about two thirds."""
    found = d.psi_r_alone
    if not found or d.step_limits is None:
        return NOT_ANALYSED
    (alone, alone_out), (sixty, sixty_out) = found[NO_LANDMARKS], found[SIXTY]
    (short_alone, short_out), (short_sixty, _) = found[NO_LANDMARKS + SHORT], found[SIXTY + SHORT]
    if sixty.mean <= PAPER_SIXTY or alone.mean < PAPER_SIXTY - SIXTY_TOLERANCE:
        return NOT_ANALYSED
    own, short = d.step_limits
    rays = d.reading.sim().num_rays
    level = "above" if alone.mean > PAPER_SIXTY else "about"
    rest = (" The step limit is how psi_r alone reaches the goal, but not all of why sigma = "
            f"60 % does: with the short limit it still reaches {short_sixty.pct()}. A possible "
            "reason, not measured here: under this reading's robot the partial landmark vectors "
            f"({rays * SIXTY_SIGMA:.1f} of the {rays} scans right on average) tell the "
            "crossing's arms apart."
            if short_sixty.mean > PAPER_SIXTY + SIXTY_TOLERANCE else
            " With the short limit sigma = 60 % is about the paper's two thirds: the step limit "
            "is the cause.")
    return ("psi_r alone finds the goal",
            f"GRLPR trained with no landmark information at all (fig6-cause: sigma = 0 %, every "
            f"scan lost, so both tilings see psi_r alone; a what-if, not one of the paper's runs) "
            f"reaches {alone.pct()} final test success in {SOURCE_WORLD}, {level} the paper's "
            f"two thirds at sigma = 60 %: under `{d.reading_name}` psi_r alone shows the way to "
            f"the goal, and landmarks, however unreliable, only add to it (sigma = 60 %: "
            f"{sixty.pct()}). psi_r cannot tell the goal's dead end from the others, so it finds "
            f"the goal by touring the world: {alone_out.pct()} of its test runs end at the step "
            f"limit, {sixty_out.pct()} at sigma = 60 %. With the step limit cut from {own} to "
            f"{short} steps (the steps that cover {BUDGET_METRES:g} m; a what-if) psi_r alone "
            f"reaches {short_alone.pct()} ({short_out.pct()} time out)." + rest +
            f" The landmark noise is the paper's: each of the {rays} scans is lost "
            "independently with probability 1 - sigma (drawn anew at every observation, our "
            "reading of \"each single landmark scan\") and then reports no landmark (\"in case "
            "of a failure, no landmark is detected\"), the \"-\" of a scan with nothing in "
            "range.")


# --- Section 5: transfer ----------------------------------------------------------------------


def _fig7(what: str, d: Diagnostics) -> Cause:
    if not d.fig7_adhoc or max(rate for rate, _ in d.fig7_adhoc.values()) <= 0.5:
        return NOT_ANALYSED
    shown = "; ".join(f"trained with {label}: {_pct(rate)} of the runs, after {steps:.0f} steps "
                      "on average" for label, (rate, steps) in d.fig7_adhoc.items())
    return ("ad-hoc runs end early", "The ad-hoc GRLPR policies collide in the office-like "
            f"targets ({shown}), so clearance and the middle band come from short runs.")


def _unseen_text(d: Diagnostics, worlds: tuple[str, ...]) -> str:
    parts = []
    for world in worlds:
        shares = d.unseen.get(world, {})
        if shares:
            parts.append(f"{world}: " + ", ".join(f"{_pct(v)} ({k})" for k, v in shares.items()))
    return "; ".join(parts)


def _escape_text(d: Diagnostics) -> str:
    if not d.with_escape:
        return ""
    shown = ", ".join(f"{w} {_pct(v)}" + (f" (without: {_pct(d.without_escape[w])})"
                                           if w in d.without_escape else "")
                      for w, v in d.with_escape.items())
    return (" With Section 5.3's escape actions in the source (fig8-escape; not part of the "
            "paper's experiment) the Eq. (5) policies collide with perfect lines (mean over "
            f"checkpoints and seeds) in {shown}.")


def _in_source_text(d: Diagnostics) -> str:
    if d.in_source_world is None:
        return ""
    own = d.unseen.get(SOURCE_WORLD, {}).get("perfect lines")
    text = (f" In {SOURCE_WORLD}, the source's own world, the same final policies collide in "
            f"{_pct(d.in_source_world)} of the runs with perfect lines (eq5-office)")
    if own is not None:
        text += f", where {_pct(own)} of the observations lack data"
    return text + "."


def _fig8(what: str, d: Diagnostics) -> Cause:
    if "after longer training" in what:
        if d.adhoc_first is None or d.adhoc_first < 0.9:
            return NOT_ANALYSED
        return ("no room for a trend", "The ad-hoc policies collide in "
                f"{_pct(d.adhoc_first)} of their runs in the office-like targets already at "
                "the first checkpoint, which leaves no room to get worse.")
    if "Conf(pi')" in what:
        return _conf_follows_checkpoint(d)
    noisy = re.search(r"target rho = (\d+)", what)
    if noisy and int(noisy.group(1)) in d.tau_prime_losses:  # rho = 10, 20: not rho = 1
        holes = _holes_turn_tau_prime_off(d)
        if holes is not None:
            return holes
    if not d.unseen:
        return NOT_ANALYSED
    worst = max(v for w in OFFICE_LIKE for v in d.unseen.get(w, {}).values())
    name = "unseen psi_r in the targets" if worst > 0.05 else "collisions with data everywhere"
    return (name, "An observation whose psi_r the source never saw with every action has no "
            "data in the Eq. (5) transfer, and Q' = 0 there makes the greedy choice arbitrary. "
            f"Measured at {SAMPLES} random poses per world and target noise (the first seed's "
            f"final source, under `{d.reading_name}`), the share of observations without data "
            f"is {_unseen_text(d, OFFICE_LIKE)}; and in the stress world "
            f"{_unseen_text(d, (STRESS_WORLD,))}." + _in_source_text(d) + _escape_text(d))


def _conf_follows_checkpoint(d: Diagnostics) -> Cause:
    """Conf's correlation with collisions, if both fall with training and little of it is
    left within a checkpoint."""
    t = d.conf_trend
    if t is None or t.pooled is None or t.within is None or len(t.by_checkpoint) < 2:
        return NOT_ANALYSED
    marks = sorted(t.by_checkpoint)
    (conf0, hit0), (conf1, hit1) = t.by_checkpoint[marks[0]], t.by_checkpoint[marks[-1]]
    if not (conf1 < conf0 and hit1 < hit0) or abs(t.within) > CONFOUND_SHARE * abs(t.pooled):
        return NOT_ANALYSED
    shown = ", ".join(f"{t.by_checkpoint[m][0]:.3f}" for m in marks)
    rho = d.reading.transfer_source_rho
    source = "perfect lines" if rho is None else f"rho = {rho}"
    return ("Conf falls as the noisy source learns",
            "Conf(pi') is a number of the source checkpoint, the same in every world and at "
            "every target noise, so the correlation over the evaluations compares checkpoints. "
            f"Under `{d.reading_name}` fig8's tabular source is trained at {source} (the "
            f"reading's transfer_source_rho): its Conf falls with training ({shown} at "
            f"{', '.join(f'{m:,}' for m in marks)} episodes) while its Eq. (5) policies collide "
            f"less ({hit0:.1%} at the first checkpoint, {hit1:.1%} at the last, mean over seeds, "
            "office-like targets and target noise). Both fall with training, so the "
            f"correlation ({t.pooled:+.2f}) has the sign of the checkpoint; compared within one "
            f"checkpoint, world and target noise (seeds only) it is {t.within:+.2f}.")


def _by_wall_text(d: Diagnostics) -> str:
    """eq5-cause's what-if in words, or a note that it is not in the folder."""
    if not d.by_wall:
        return (" (eq5-cause, which runs the same policies with tau' by wall identity, is not "
                "in this folder.)")
    shown = "; ".join(f"{world} {rates['piece'].pct()} -> {rates['wall'].pct()}"
                      for world, rates in d.by_wall.items() if world)
    return (f" With only this flip removed (eq5-cause: the same final Eq. (5) policies at "
            f"target rho = {TARGET_RHO}, tau' computed by wall identity, set when the pieces of "
            "one wall meet both regions; a what-if, not the paper's) the collisions fall from "
            f"tau' as in the paper to tau' by wall: {shown}.")


def _holes_turn_tau_prime_off(d: Diagnostics) -> Cause | None:
    """The cause of the Eq. (5) collisions under target noise, if measured to hold: holes turn
    set tau' bits off often (>= 5 %), and, where eq5-cause ran, tau' by wall collides less."""
    at10, at20 = d.tau_prime_losses.get(10), d.tau_prime_losses.get(20)
    if not at10 or np.mean([x.off_by_piece for x in at10]) < 0.05:
        return None
    every = d.by_wall.get("")
    if every and not every["wall"].mean < every["piece"].mean:
        return None
    cover10, cover20 = _cover_text(d, 10), _cover_text(d, 20)
    sim = d.reading.sim(rho=10)
    formula = (f" ((rho + 1) / 2 x {sim.hole_width:g} m / {sim.hole_unit_length:g} m = "
               f"{cover10} at rho = 10, {cover20} at rho = 20)") if cover10 else ""
    again = "" if not at20 else f" and {loss_text(at20)} at rho = 20"
    return ("holes turn tau' off", "tau'(R_i) is set when one detected piece crosses the border "
            "between R(i+1) and R(i) (Eq. (1)). Under hole noise a set bit turns off exactly when "
            f"a hole covers that crossing point: as often as holes cover wall{formula}, whatever "
            f"the region layout. Measured at {LOSS_SAMPLES} random poses per "
            f"world under `{d.reading_name}` (split regions, bits set with perfect lines): holes "
            f"turn off {loss_text(at10)} of them at rho = 10{again}; by wall identity "
            f"{loss_text(at10, 'wall')} at rho = 10. An Eq. (5) policy sees psi_r alone, so a "
            "lost bit makes the observation that of a place where no wall crosses that border."
            + _by_wall_text(d))


def _eq5_office(what: str, d: Diagnostics) -> Cause:
    own = d.unseen.get(SOURCE_WORLD, {}).get("perfect lines")
    if own is None or own > 0.05:
        return NOT_ANALYSED
    return ("collisions in the training world",
            f"Only {_pct(own)} of the observations in {SOURCE_WORLD} lack data in the Eq. (5) "
            "transfer with perfect lines, so these collisions are not unseen psi_r: the "
            "transfer's psi_r-only policy fails where the learned one had landmarks to tell "
            "places apart (docs/results/README.md traces such a collision for first-guess: a "
            "U-turn in a dead end, Section 5.3's first failure case).")


def _conf(what: str, d: Diagnostics) -> Cause:
    if "increases" in what and "rho = 10" in what and d.noisy_source_rows is not None:
        first, end = d.noisy_source_rows
        success = d.noisy_source_success.pct() if d.noisy_source_success else "n/a"
        return ("a tabular source under noise",
                f"The tabular source at rho = 10 reaches {success} final test success and its "
                f"table grows from {first:,.0f} observations at the first checkpoint to "
                f"{end:,.0f} at the end (no generalisation under noise: each flip is a new "
                "observation), and the votes of the noisy observations disagree.")
    if "at the end of training" in what and len(d.conf_end) == 2:
        ratio = d.conf_end["rho = 10"].mean / d.conf_end["perfect lines"].mean
        paper = PAPER_CONF["rho = 10"] / PAPER_CONF["perfect lines"]
        return ("Conf's scale",
                "Conf's scale depends on the world (how many psi_r codes get data for every "
                "action), the training length and our readings of Eq. (5)'s ties and "
                "denominator (docs/transfer.md); the paper's world is not available. With "
                f"line noise (rho = 10) Conf is {ratio:.2f} times its perfect-lines value "
                f"(paper: {paper:.2f}).")
    return NOT_ANALYSED
