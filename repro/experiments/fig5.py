"""Fig. 5: GRLPR, Eq. (1), learning with line detection noise (Section 4.1).

- fig5: perfect lines and rho in {1, 10, 20} (Fig. 5 top).
- fig5-prolong: rho = 20 with and without prolongation 0.05 m, rho = 1 for reference, and
  prolongation 0.10 m (half a hole: every hole closes) (Fig. 5 bottom).
"""

from __future__ import annotations

from pathlib import Path

from repro.claims import Claim, monotone, status
from repro.data import final, mean_over_training, series_runs
from repro.plans import Experiment, Plan, Scale, Series, Setup

PAPER_SUCCESS = "95 % (reached up to rho = 20)"


def fig5_plan(setup: Setup) -> Plan:
    return Plan("fig5", "Fig. 5 (top): learning with line detection noise rho", (
        Series("perfect lines", setup.run()), Series("rho = 1", setup.run(rho=1)),
        Series("rho = 10", setup.run(rho=10)), Series("rho = 20", setup.run(rho=20))))


def prolong_plan(setup: Setup) -> Plan:
    return Plan("fig5-prolong", "Fig. 5 (bottom): prolongation at rho = 20", (
        Series("rho = 20", setup.run(rho=20)),
        Series("rho = 20, prolongation 5 cm", setup.run(rho=20, prolongation=0.05)),
        Series("rho = 1", setup.run(rho=1)),
        # half a hole's width: every 20 cm hole closes (the paper: "a few centimetres")
        Series("rho = 20, prolongation 10 cm", setup.run(rho=20, prolongation=0.1))))


def fig5_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    runs = {s.label: series_runs(plan, s.label, seeds, out) for s in plan.series}
    rows = []
    for label, found in runs.items():
        st = final(found, "final_success_rate")
        rows.append(Claim("fig5", f"test success after {scale.episodes:,} episodes, {label}",
                          PAPER_SUCCESS, st.pct(), "mean >= 95 %", status(st.mean >= 0.95, st)))
    collisions = {label: final(found, "final_collision_rate") for label, found in runs.items()}
    means = [s.mean for s in collisions.values()]
    rows.append(Claim("fig5", "final collisions differ little between noise levels",
                      "small differences", "; ".join(f"{k}: {s.pct()}" for k, s in
                                                     collisions.items()),
                      "max - min of the means <= 5 points",
                      status(max(means) - min(means) <= 0.05, *collisions.values())))
    area = {label: mean_over_training(found) for label, found in runs.items()}
    rows.append(Claim("fig5", "learning is slower with more noise (mean test success over "
                      "training)", "slower as rho grows",
                      "; ".join(f"{k}: {s.pct()}" for k, s in area.items()),
                      "non-increasing in rho (2-point tolerance)",
                      status(monotone([s.mean for s in area.values()]), *area.values())))
    return rows


def prolong_claims(plan: Plan, scale: Scale, seeds: list[int], out: Path) -> list[Claim]:
    without, prolonged, low, closed = (
        mean_over_training(series_runs(plan, s.label, seeds, out)) for s in plan.series)
    final_prolonged = final(series_runs(plan, plan.series[1].label, seeds, out),
                            "final_success_rate")
    final_closed = final(series_runs(plan, plan.series[3].label, seeds, out),
                         "final_success_rate")
    return [
        Claim("fig5-prolong", "prolongation improves learning at rho = 20 (mean test success "
              "over training)", "significant improvement",
              f"with {prolonged.pct()}, without {without.pct()}", "with > without",
              status(prolonged.mean > without.mean, prolonged, without)),
        Claim("fig5-prolong", "with prolongation rho = 20 is comparable to very low noise",
              "comparable to rho = 1", f"with {prolonged.pct()}, rho = 1 {low.pct()}",
              "means within 5 points", status(abs(prolonged.mean - low.mean) <= 0.05,
                                              prolonged, low)),
        Claim("fig5-prolong", f"test success after {scale.episodes:,} episodes, rho = 20 with "
              "prolongation", "(not stated)", final_prolonged.pct(), "-", "info"),
        Claim("fig5-prolong", "with 10 cm prolongation (every 20 cm hole closes) rho = 20 is "
              "comparable to very low noise (mean test success over training)",
              "comparable to rho = 1", f"10 cm {closed.pct()}, rho = 1 {low.pct()}",
              "means within 5 points", status(abs(closed.mean - low.mean) <= 0.05, closed, low)),
        Claim("fig5-prolong", f"test success after {scale.episodes:,} episodes, rho = 20 with "
              "10 cm prolongation", PAPER_SUCCESS, final_closed.pct(),
              "mean >= 95 %", status(final_closed.mean >= 0.95, final_closed)),
    ]


EXPERIMENTS = (Experiment("fig5", fig5_plan, fig5_claims),
               Experiment("fig5-prolong", prolong_plan, prolong_claims))
