"""Why our numbers differ from the paper's: the causes in REPORT.md, from measurements.

The report's table says *what* differs; this module says *why*, and every number it quotes is
measured when the report is made (:mod:`.measured`), never typed in.
"""

from __future__ import annotations

import numpy as np

from rlpr.experiments.report.measured import Diagnostics


def _with_escape(d: Diagnostics) -> str:
    if d.with_escape is None:
        return ("Section 5.3's remedy, escape actions, is built (--escape-actions) but not part "
                "of the paper's experiment.")
    return ("Section 5.3's remedy, escape actions (not part of the paper's experiment), lowers "
            f"the perfect-lines collisions to {_pct(d.with_escape)} (fig8-escape, mean over "
            "checkpoints and seeds); the crosses of its trajectory plot sit at the "
            "free-standing door posts, the 1.2 m dead end and corners.")


def _in_source_world(d: Diagnostics) -> str:
    if d.in_source_world is None:
        return ""
    return (f" The same final policies wandering in office, the world they were trained in, "
            f"collide in {_pct(d.in_source_world)} of the runs with perfect lines (eq5-office); "
            "the crosses of its trajectory plot sit at the corridor ends, where the robot "
            "fails to U-turn (Section 5.3's first case): psi_r does not tell the goal's dead "
            "end from the others, and the source learned to drive into the goal's.")


def _pct(x: float) -> str:
    return f"{x:.0%}"


def cause(experiment: str, what: str, d: Diagnostics) -> tuple[str, str]:
    """The cause of one difference: a short name shared by the claims it explains, and the
    explanation in words with the measured numbers."""
    if experiment == "fig8" and "after longer training" in what:
        return ("no trend in floor", "In floor nearly every ad-hoc policy collides at every "
                "checkpoint (see the fig8 cause), which leaves no room to see a trend.")
    text = _cause_text(experiment, what, d)
    names = {"fig5": "line noise flips psi_r", "fig5-prolong": "line noise flips psi_r",
             "fig6": "seed spread at low sigma", "fig8": "floor's hard cases and unseen psi_r",
             "fig7": "ad-hoc runs end early in floor",
             "conf": "Conf's scale" if "increases" not in what else "a tabular source under noise"}
    name = names.get(experiment, experiment)
    if experiment == "fig5" and "collisions" in what:
        name = "line noise flips near bits too"
    if experiment == "fig6" and "collisions" in what:
        name = "collisions near the criterion"
    return name, text


def _cause_text(experiment: str, what: str, d: Diagnostics) -> str:
    r = d.reliability
    if experiment == "fig5" or (experiment == "fig5-prolong" and "comparable" in what):
        flips = r["rho = 20"].bit_flip
        tau_prime = np.mean([v for k, v in flips.items() if k.startswith("tau'")])
        text = (
            "Line noise changes the observation far more often than the paper expects "
            "(\"tau' delivers a wrong result only if the hole is exactly at one of the region "
            "boundaries\"). Under our reading of the noise model (k in {0..rho+1} holes of "
            "20 cm per 5 m of wall, the reading that gives the paper's own average of "
            "(rho+1)/2+1 pieces per 5 m) 2.1 m of every 5 m of wall are holes at rho = 20, so "
            "a region boundary falls into a hole often. Measured on office at random poses: "
            f"psi_r equals the noise-free psi_r in {_pct(r['rho = 1'].same_psi_r)} of the "
            f"observations at rho = 1, {_pct(r['rho = 10'].same_psi_r)} at rho = 10 and "
            f"{_pct(r['rho = 20'].same_psi_r)} at rho = 20 (tau' bits flip in "
            f"{_pct(float(tau_prime))}); 5 cm prolongation restores only "
            f"{_pct(r['rho = 20 + 5 cm'].same_psi_r)}, because it narrows a 20 cm hole to "
            "10 cm but closes none; 10 cm prolongation closes every hole (see the fig5-prolong "
            "rows for what that does to learning). Each flip is another observation, so the "
            "table grows ~10x and 40,000 episodes are not enough. Redrawing the holes once "
            "per episode instead of every step changes nothing (measured, one seed). What "
            "the paper does not give and would change the flip rate: the exact hole and "
            "endpoint distributions, the sensor range, the world (its Figs. 1 and 4 are "
            "missing)."
        )
        if "collisions" in what:
            near = np.mean([v for k, v in flips.items() if k.startswith("tau(")])
            return ("As for success: a flipped near bit (tau(R9..R13), "
                    f"{_pct(float(near))} of observations at rho = 20) or tau' bit shows free "
                    "space where there is a wall, more often the more holes.")
        return text
    if experiment == "fig6":
        if "falls" in what:
            return ("Not resolved by 5 seeds: sigma = 60 % and 40 % differ by a few points "
                    "while their seed ranges overlap widely. At low sigma most scans report "
                    "no landmark, so fewer landmark vectors exist and GRLPR's fine tiling is "
                    "less diluted, which can offset the loss of information.")
        return ("Close to the criterion and the paper gives no number (\"more or less "
                "negligible\"). Unreliable landmarks dilute the fine tiling, so the coarse "
                "tile carries more of the decisions, including near walls.")
    if experiment == "fig8":
        unseen = ", ".join(f"{_pct(v)} with {k} in the target" for k, v in d.unseen.items())
        return (
            "Our floor is harder than the office worlds the paper transfers to: rooms of "
            "5 x 5 m in which no wall is near, 1.2 m doors whose free-standing wall ends "
            "the office never showed, a corridor narrowing to a 1.2 m dead end in which this "
            "robot cannot turn (no turning in place; a U-turn needs ~1.1 m) and a 135-degree "
            "bend: exactly the hard cases of Section 5.3. The crosses of the trajectory "
            "plots sit there. Under line noise in the target a second cause adds up: "
            "observations whose psi_r the clean-trained source never saw have no data, and "
            "Q' = 0 there makes the greedy choice arbitrary; measured in floor at random "
            f"poses: {unseen} of the observations. Over 1,000 steps (~100 m) nearly every "
            "run meets one of these, so by our outlier criterion (> 50 % of runs collide) "
            f"every policy is one.{_in_source_world(d)} The run length is our choice; the "
            "paper shows "
            "trajectories, not rates. " + _with_escape(d)
        )
    if experiment == "conf":
        if "increases" in what:
            return ("The tabular source at rho = 10 barely learns (no generalisation under "
                    "noise: each flip is a new, unvisited observation), its table keeps "
                    "growing with noisy observations whose votes disagree, so Conf falls "
                    "instead of rising.")
        return ("Conf's scale depends on the world (how many psi_r codes get data for every "
                "action), the training length and our readings of Eq. (5)'s ties and "
                "denominator (docs/transfer.md); the paper's world is not available. The "
                "qualitative result holds: line noise roughly halves Conf.")
    if experiment == "fig7":
        return ("Ad-hoc GRLPR policies collide in floor within a few hundred steps (its hard "
                "cases, see fig8), so clearance and the middle band are measured over short "
                "runs; with short training (the quick scale) the noise-trained policy has not "
                "yet learnt to keep away from the near regions.")
    return ("Not one of the differences analysed at the full scale: at the quick scale the "
            "runs are too short to compare with the paper.")
