"""Fig. 6: GRLPR, Eq. (1), perfect lines, learning with unreliable landmarks sigma."""

from __future__ import annotations

from pathlib import Path

from repro.claims import Claim, monotone, status
from repro.data import final, series_runs
from repro.plans import Experiment, Plan, Scale, Series, Setup

SIGMAS = (0.95, 0.85, 0.60, 0.40, 0.20)
PAPER_SIXTY = 2 / 3  # "the goal is reached in about two third of the test runs" at sigma = 60 %
SIXTY_TOLERANCE = 0.10  # [choice] "about": within 10 points


def fig6_plan(setup: Setup) -> Plan:
    return Plan("fig6", "Fig. 6: learning with unreliable landmarks sigma", tuple(
        Series(f"sigma = {round(s * 100)} %", setup.run(sigma=s)) for s in SIGMAS))


def fig6_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    runs = {s.label: series_runs(plan, s.label, seeds, out) for s in plan.series}
    success = {k: final(v, "final_success_rate") for k, v in runs.items()}
    collisions = {k: final(v, "final_collision_rate") for k, v in runs.items()}
    sixty = success["sigma = 60 %"]
    return [
        Claim("fig6", f"test success after {scale.episodes:,} episodes, sigma = 60 %",
              "about two thirds", sixty.pct(),
              f"mean within {SIXTY_TOLERANCE * 100:.0f} points of {PAPER_SIXTY * 100:.1f} %",
              status(abs(sixty.mean - PAPER_SIXTY) <= SIXTY_TOLERANCE, sixty)),
        Claim("fig6", "success falls as sigma falls", "lower for higher distortion",
              "; ".join(f"{k}: {s.pct()}" for k, s in success.items()),
              "non-increasing from 95 % to 20 % (2-point tolerance)",
              status(monotone([s.mean for s in success.values()]), *success.values())),
        Claim("fig6", "collisions negligible for every sigma", "more or less negligible",
              "; ".join(f"{k}: {s.pct()}" for k, s in collisions.items()),
              "every mean <= 5 %",
              status(all(s.mean <= 0.05 for s in collisions.values()), *collisions.values())),
    ]


EXPERIMENTS = (Experiment("fig6", fig6_plan, fig6_claims),)
