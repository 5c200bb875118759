"""fig6-cause: how much of Fig. 6's success psi_r alone gives, measured by two what-ifs.

Fig. 6 finds "about two thirds" of the test runs reaching the goal at sigma = 60 %, "because
the goal area is located behind a crossing, and reaching it is subject to a decision, which
is hard to draw when the agent is that uncertain of where it is". How much the landmarks
decide depends on how far psi_r alone gets. Two runs of GRLPR (Eq. (1), perfect lines, in
``office``) measure it; neither is one of the paper's runs:

- **sigma = 0 %**: every landmark scan is lost, so both of GRLPR's tilings see psi_r alone
  (the fine tile's landmark vector is always "-" x 7). Our sigma model is the paper's words:
  each of the seven scans is lost independently with probability 1 - sigma (drawn anew at
  every observation: our reading of "each single landmark scan"), and a lost scan reports
  "no landmark", the same "-" as a scan with nothing in range (``sim/kernels/sensing.py``);
- **a shorter step limit**: sigma = 0 % and fig6's sigma = 60 % (its run, shared) again, with
  the reading's step limit cut to :data:`BUDGET_METRES` of forward steps. A policy over psi_r
  alone cannot tell the goal's dead end from the others and finds it by touring the office;
  the step limit decides whether the tour fits. [choice] 60 m is the first-guess reading's
  budget (400 steps of 0.15 m), the reading under which fig6 meets the paper's two thirds.

Their rows are information; the cause of fig6's sigma = 60 % row in
``repro/report/causes.py`` quotes them.
"""

from __future__ import annotations

import math
from pathlib import Path

from repro.claims import Claim
from repro.data import Stat, final, series_runs
from repro.plans import Experiment, Plan, Scale, Series, Setup
from rlpr.readings import Reading

BUDGET_METRES = 60.0  # [choice] the what-if's travel budget: first-guess's 400 x 0.15 m
SIXTY_SIGMA = 0.6  # [paper] Fig. 6's "about two thirds" level
NO_LANDMARKS = "sigma = 0 %"
SIXTY = "sigma = 60 %"  # fig6's series (the same run)
SHORT = ", short step limit"


def budget_step_limit(reading: Reading) -> int:
    """The step limit whose forward steps cover :data:`BUDGET_METRES` (at least 200, the
    readings' lower bound): 272 under calibrated (0.221 m), 400 under first-guess (0.15 m)."""
    return max(200, math.ceil(round(BUDGET_METRES / reading.forward_step, 6)))


def cause_plan(setup: Setup) -> Plan:
    short = budget_step_limit(setup.reading)
    return Plan("fig6-cause", "How far psi_r alone gets in office: no landmarks (sigma = 0 %), "
                f"and a {BUDGET_METRES:g} m step limit (what-ifs)", (
                    Series(NO_LANDMARKS, setup.run(sigma=0.0)),
                    Series(SIXTY, setup.run(sigma=SIXTY_SIGMA)),
                    Series(NO_LANDMARKS + SHORT, setup.run(sigma=0.0, step_limit=short)),
                    Series(SIXTY + SHORT, setup.run(sigma=SIXTY_SIGMA, step_limit=short))))


def outcomes(plan: Plan, seeds: list[int], out: Path) -> dict[str, tuple[Stat, Stat]]:
    """Per series: (final test success, final timeout rate) over seeds."""
    runs = {s.label: series_runs(plan, s.label, seeds, out) for s in plan.series}
    return {label: (final(found, "final_success_rate"), final(found, "final_timeout_rate"))
            for label, found in runs.items()}


def step_limits(plan: Plan) -> tuple[int, int]:
    """(the reading's step limit, the what-if's)."""
    return tuple(int(plan.get(label).run.reading["step_limit"])  # type: ignore[return-value]
                 for label in (SIXTY, SIXTY + SHORT))


def cause_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    found = outcomes(plan, seeds, out)
    own, short = step_limits(plan)

    def cell(label: str) -> str:
        success, timeouts = found[label]
        return f"{label.split(',')[0]}: {success.pct()}, timeouts {timeouts.pct()}"

    return [
        Claim("fig6-cause", f"final test success after {scale.episodes:,} episodes with no "
              "landmark information (sigma = 0 %: every scan lost, GRLPR sees psi_r alone), "
              "beside sigma = 60 %", "(not one of the paper's runs; Fig. 6 at sigma = 60 %: "
              "about two thirds)", f"{cell(NO_LANDMARKS)}; {cell(SIXTY)} (step limit {own})",
              "-", "info"),
        Claim("fig6-cause", f"the same with a {BUDGET_METRES:g} m step limit (what-if, not the "
              "paper's: the reading's limit cut to the steps that cover "
              f"{BUDGET_METRES:g} m)", "(not one of the paper's runs)",
              f"{cell(NO_LANDMARKS + SHORT)}; {cell(SIXTY + SHORT)} (step limit {short})",
              "-", "info"),
    ]


EXPERIMENTS = (Experiment("fig6-cause", cause_plan, cause_claims),)
