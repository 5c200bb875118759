"""``rlpr-lab reproduce``: the whole pipeline at quick scale, run sharing, reports, errors."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

import repro
from app.cli import main
from repro import EXPERIMENTS, FULL, QUICK, Scale, jobs_for, plans
from repro.configs import checkpoint_episodes
from repro.data import Stat, smooth
from repro.experiment_worlds import OFFICE_LIKE, TARGETS
from repro.experiments.fig6_cause import budget_step_limit
from repro.sweep import job_key
from rlpr.readings import DEFAULT_READING, get_reading

ROOT = Path(__file__).resolve().parents[2]


def _source_label() -> str:
    """conf's series that is also fig8's tabular source under the default reading (its
    transfer_source_rho), or None when fig8 trains its source at another noise."""
    rho = get_reading(DEFAULT_READING).transfer_source_rho
    return {None: "perfect lines", 10: "rho = 10"}.get(rho, "")


def _key(experiment: str, label: str, seed: int = 0) -> str:
    plan = plans(FULL)[experiment]
    run = next(s.run for s in plan.series if s.label == label)
    return job_key("train", run.model_dump(), seed)


def test_runs_are_shared_between_experiments() -> None:
    assert _key("fig5", "rho = 20") == _key("fig5-prolong", "rho = 20")
    assert _key("fig5", "rho = 1") == _key("fig5-prolong", "rho = 1")
    assert _key("fig7", "perfect lines") == _key("fig8", "grlpr")
    source_rho = get_reading(DEFAULT_READING).transfer_source_rho
    if _source_label():
        assert _key("conf", _source_label()) == _key("fig8", "tabular")
    else:  # a source noise conf does not train at: fig8's source is a run of its own
        assert _key("fig8", "tabular") not in {_key("conf", "perfect lines"),
                                                _key("conf", "rho = 10")}
    assert _key("fig5", "rho = 20") != _key("fig5", "rho = 20", seed=1)
    assert _key("fig5", "rho = 20") != _key("fig5-prolong", "rho = 20, prolongation 5 cm")
    every = jobs_for(list(plans(FULL).values()), FULL, [0, 1])
    trains = [j for j in every if j.kind == "train"]
    # 4 (fig5) + 2 (prolongation 5 and 10 cm) + 5 (fig6) + 2 (fig7) + 2 (conf: perfect
    # lines and rho 10; fig8's tabular source is one of them unless the reading trains it at
    # another noise) + 2 (transfer-init in loop: from scratch and initialised; its source is
    # fig8's) + 1 (fig8-escape: tabular with escape actions) + fig6-cause: sigma = 0 % and,
    # where its 60 m budget is not the reading's own step limit, both at that limit
    reading = get_reading(DEFAULT_READING)
    what_if = 2 if budget_step_limit(reading) != reading.step_limit else 0
    per_seed = 16 + len({None, 10, source_rho}) + 1 + what_if
    assert len(trains) == per_seed * 2 == len({j.key for j in trains})
    evals = [j for j in every if j.kind == "eval"]
    assert len(evals) == evals_per_seed(FULL) * 2
    assert all(d in {j.key for j in trains} for j in every for d in j.depends)


def evals_per_seed(scale: Scale) -> int:
    """fig8: 3 methods x 4 worlds x checkpoints x 4 target noises; fig7: 2 runs x 4 worlds, of
    which the perfect-lines run's are fig8's ad-hoc ones at the last checkpoint; fig8-escape:
    4 worlds x checkpoints x 4 noises; eq5-office: 4 noises in office; eq5-cause: tau' by wall
    in the 3 office-like targets (its evaluations with the paper's tau' are fig8's)."""
    worlds = len(TARGETS)
    return (3 * worlds * scale.checkpoints * 4 + worlds + worlds * scale.checkpoints * 4 + 4
            + len(OFFICE_LIKE))


def test_eq5_cause_shares_fig8s_runs_and_adds_only_the_what_if() -> None:
    """eq5-cause's evaluations with the paper's tau' are fig8's own jobs (same keys, so a
    folder with fig8 finished runs only the what-if), and the what-if is in its key."""
    every = plans(FULL)
    assert _key("eq5-cause", "tabular") == _key("fig8", "tabular")
    fig8 = {j.key for j in jobs_for([every["fig8"]], FULL, [0, 1])}
    cause = [j for j in jobs_for([every["eq5-cause"]], FULL, [0, 1]) if j.kind == "eval"]
    paper = [j for j in cause if "tau_prime" not in j.config]
    what_if = [j for j in cause if j.config.get("tau_prime") == "wall"]
    assert len(paper) == len(what_if) == 2 * len(OFFICE_LIKE) == len(cause) // 2
    assert {j.key for j in paper} <= fig8 and not {j.key for j in what_if} & fig8
    assert {j.config["rho"] for j in cause} == {10}
    assert all(j.config["checkpoint"] == FULL.episodes for j in cause)
    # the what-if's runs mostly survive: the cost model gives them perfect-lines lengths
    assert min(j.cost for j in what_if) > max(j.cost for j in paper if not
                                               j.config["trajectories"])


def test_every_transfer_experiment_evaluates_in_every_target() -> None:
    every = plans(FULL)
    assert TARGETS == ("loop", "wing", "annex", "floor")
    for name in ("fig7", "fig8", "fig8-escape"):
        assert {item.world for item in every[name].evals} == set(TARGETS), name
    fig8 = every["fig8"].evals
    for method in ("vote", "weighted", "adhoc"):
        mine = [i for i in fig8 if i.method == method]
        assert len(mine) == len(TARGETS) * FULL.checkpoints * 4
    assert {item.world for item in every["eq5-office"].evals} == {"office"}
    # the report shows few trajectories: fig7 2, fig8 4, fig8-escape 2, eq5-office 1
    drawn = {name: [i for i in every[name].evals if i.trajectories_seed0]
             for name in ("fig7", "fig8", "fig8-escape", "eq5-office")}
    assert {k: len(v) for k, v in drawn.items()} == {"fig7": 2, "fig8": 4, "fig8-escape": 2,
                                                      "eq5-office": 1}
    assert {i.world for i in drawn["fig7"]} == {"loop"}
    assert every["transfer-init"].series[1].run.world == "loop"


def test_keys_are_stable_and_follow_the_config() -> None:
    config = plans(FULL)["fig5"].series[0].run.model_dump()
    assert job_key("train", config, 3) == job_key("train", dict(reversed(config.items())), 3)
    changed = {**config, "train": {**config["train"], "episodes": 39_900}}
    assert job_key("train", changed, 3) != job_key("train", config, 3)
    assert re.fullmatch(r"[0-9a-f]{16}", job_key("train", config, 3))


def test_checkpoints_and_helpers() -> None:
    assert checkpoint_episodes(40_000, 100, 5) == [8_000, 16_000, 24_000, 32_000, 40_000]
    assert checkpoint_episodes(2_000, 100, 5) == [400, 800, 1_200, 1_600, 2_000]
    assert checkpoint_episodes(250, 100, 5) == [100, 200, 250]
    np.testing.assert_allclose(smooth(np.array([1.0, 0.0, 1.0, 1.0]), 2), [1, 0.5, 0.5, 1])
    stat = Stat.of([0.5, 0.7, 0.6])
    assert (stat.mean, stat.low, stat.high) == pytest.approx((0.6, 0.5, 0.7))
    assert stat.pct() == "60.0% (50%-70%)" and Stat.of([]).pct() == "n/a"


# ``--quick`` made smaller for the suite: the same pipeline, every experiment, each checkpoint
# and evaluation, at 1,000 episodes a run instead of 2,000 (83 s of CI's ten minutes; about
# 45 s at this scale). Below it the report's rows go "no data" (at 600 the first checkpoint,
# 120 episodes, has no Conf(pi') yet) and at 300 two of fig8's checkpoints fall on one episode.
SMOKE = dataclasses.replace(QUICK, episodes=1_000, conf_every=100)


@pytest.mark.slow(seconds=50)
def test_reproduce_all_quick(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                             monkeypatch: pytest.MonkeyPatch) -> None:
    """The CI smoke test: every experiment at (a smaller) quick scale, one seed, one worker."""
    monkeypatch.setattr(repro, "QUICK", SMOKE)  # what ``reproduce --quick`` runs
    out = tmp_path / "repro"
    assert main(["reproduce", "all", "--quick", "--seeds", "1", "--out", str(out),
                 "--workers", "1", "--quiet"]) == 0
    report = (out / "REPORT.md").read_text()
    header = f"| experiment | claim | paper | ours: {DEFAULT_READING} | criterion | status |"
    assert header in report
    rows = [line for line in report.splitlines() if line.startswith("| ")][1:]
    for name in EXPERIMENTS:
        assert any(row.startswith(f"| {name} |") for row in rows), name
        assert (out / DEFAULT_READING / name / f"{name}-runs.csv").is_file()
    assert all(row.rstrip(" |").rsplit("| ", 1)[1] in ("matches", "differs", "info")
               for row in rows)
    assert "## Differences and their causes" in report
    differs = [row for row in rows if row.endswith("| differs |")]
    # every difference names its cause, and every cause named is explained once
    assert report.count("Cause: *") == len(differs)
    assert "### The causes" in report or not differs
    assert "Cause: *not measured*" not in report
    assert "Quick scale" in report and "not comparable" in report
    for stem in ("fig5/fig5-curves", "fig5-prolong/fig5-prolong-curves", "fig6/fig6-curves",
                 "fig6-cause/fig6-cause-curves", "fig7/fig7-metrics", "fig8/fig8-collisions",
                 "eq5-cause/eq5-cause-collisions", "conf/conf",
                 "transfer-init/transfer-init-curves"):
        for suffix in (".png", ".svg"):
            path = out / DEFAULT_READING / f"{stem}{suffix}"
            assert path.is_file() and path.stat().st_size > 1000, path
    assert len(list(out.glob(f"{DEFAULT_READING}/fig7/fig7-trajectories-*.png"))) == 2
    assert len(list(out.glob(f"{DEFAULT_READING}/fig8/fig8-trajectories-*.png"))) == 4
    assert len(list(out.glob(f"{DEFAULT_READING}/eq5-office/eq5-office-trajectories-*.png"))) == 1
    assert len(list(out.glob(f"{DEFAULT_READING}/fig8-escape/fig8-escape-trajectories-*.png"))) == 2
    # loop at target rho = 10, tau' as in the paper (fig8's picture) and by wall (the what-if)
    assert {p.name for p in out.glob(f"{DEFAULT_READING}/eq5-cause/*-trajectories-*.png")} == {
        "eq5-cause-trajectories-vote-tabular-loop-rho10.png",
        "eq5-cause-trajectories-vote-tabular-loop-rho10-tau-by-wall.png"}
    runs = sorted((out / "runs").iterdir())
    assert len(runs) == 21  # 18, and fig6-cause's sigma = 0 % and its two what-ifs
    for run in runs:
        for name in ("config.json", "curves.csv", "conf.csv", "policy.npz", "summary.json",
                     "done.json"):
            assert (run / name).is_file(), run / name
        assert len(list((run / "checkpoints").glob("policy-*.npz"))) == SMOKE.checkpoints
        lines = (run / "curves.csv").read_text().splitlines()
        world = json.loads((run / "config.json").read_text())["world"]
        episodes = SMOKE.episodes if world == "office" else SMOKE.transfer_episodes
        assert world in ("office", "loop")
        assert len(lines) == 1 + episodes // 100
    assert len(list((out / "evals").glob("*/done.json"))) == evals_per_seed(SMOKE)
    capsys.readouterr()
    # a second invocation finds every run: nothing is redone, the report is rewritten
    assert main(["reproduce", "fig5-prolong", "--quick", "--seeds", "1", "--out", str(out),
                 "--quiet"]) == 0
    assert capsys.readouterr().out.startswith("0 job(s) run, 4 reused")
    # a result edited by hand past any sense is not reported (7.5 was printed as 750 %): the
    # job runs again; a curves.csv that does not read is one line naming it
    job = next(j for j in jobs_for([plans(SMOKE)["fig5-prolong"]], SMOKE, [0])
               if j.kind == "train")
    folder = out / "runs" / job.key
    done = json.loads((folder / "done.json").read_text())
    rate = next(k for k in done if k.endswith("_rate"))
    (folder / "done.json").write_text(json.dumps({**done, rate: 7.5}))
    assert main(["reproduce", "fig5-prolong", "--quick", "--seeds", "1", "--out", str(out),
                 "--quiet"]) == 0
    assert capsys.readouterr().out.startswith("1 job(s) run, 3 reused")
    assert json.loads((folder / "done.json").read_text())[rate] <= 1
    assert "750.0%" not in (out / "REPORT.md").read_text()
    curves = folder / "curves.csv"
    header, first, *rest = curves.read_text().splitlines()
    curves.write_text("\n".join([header, "x" + first[1:], *rest]) + "\n")
    assert main(["reproduce", "fig5-prolong", "--quick", "--seeds", "1", "--out", str(out),
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"rlpr-lab: error: {curves}: line 2: ") and "not a number" in err
    assert len(err.splitlines()) == 1


def test_the_help_says_what_quick_runs(capsys: pytest.CaptureFixture[str]) -> None:
    from repro.experiments.transfer_init import TARGET_WORLD

    with pytest.raises(SystemExit):
        main(["reproduce", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert (f"smoke scale: {QUICK.episodes:,} episodes per run (transfer-init: "
            f"{QUICK.transfer_episodes} in {TARGET_WORLD})") in text


def test_dry_run_lists_jobs_and_estimates(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "all", "--seeds", "5", "--out", str(tmp_path / "x"),
                 "--workers", "2", "--dry-run"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    # 21 training runs and 331 evaluations per seed
    assert last.startswith("1760 of 1760 job(s) to run; estimated")
    minutes = float(re.search(r"about ([0-9.]+) min", last).group(1))  # type: ignore[union-attr]
    # the committed run of this command (docs/results) took 9,671 core-seconds of training
    # and about 496 of evaluation: 85 minutes on 2 workers (it had estimated 30); fig6-cause,
    # added since, adds 15 runs of about 80-140 s each (measured: 70-141 s)
    assert 93 <= minutes <= 103
    assert last.endswith("on 2 worker(s)")
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("reading", ["calibrated", "first-guess"])
def test_the_cost_model_fits_the_committed_runs(reading: str) -> None:
    """--dry-run's estimate against what the 2026-12-15 reproduction's 90 runs took (both
    readings; its calibrated timings are kept in docs/results/timings-2026-12-15/: the
    2026-12-25 run's seconds are not costs, it was paused and shared with tests)."""
    import csv

    from repro.configs import RunConfig
    from repro.plans import train_cost

    measured, estimated = {}, {}
    committed = []
    results = ROOT / "docs" / "results"
    for name, plan in plans(FULL, reading).items():
        path = (results / "timings-2026-12-15" / "calibrated" / f"{name}-runs.csv"
                if reading == "calibrated" else results / reading / name / f"{name}-runs.csv")
        if not path.is_file():  # an experiment added since (eq5-cause, fig6-cause)
            continue
        committed.append(plan)
        for row in csv.DictReader(path.read_text().splitlines()):
            measured[row["key"]] = float(row["seconds"])
    for job in jobs_for(committed, FULL, list(range(5))):
        if job.kind == "train":
            estimated[job.key] = train_cost(RunConfig.model_validate(job.config), reading)
    assert set(measured) == set(estimated) and len(measured) == 90
    assert sum(estimated.values()) == pytest.approx(sum(measured.values()), rel=0.1)


@pytest.mark.parametrize("argv, message", [
    (["--seeds", "0"], "--seeds: expected a number from 1 to 1000, got 0"),
    (["--workers", "0"], "--workers: expected 1 to"),
    (["--workers", "100000"], "(--dask for more machines), got 100000"),
    (["--workers", "2", "--dask", "tcp://127.0.0.1:1"], "exclude each other"),
    (["--dask", "localhost"], "--dask: expected a scheduler address"),
])
def test_user_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str],
                     message: str) -> None:
    assert main(["reproduce", "fig5", "--quick", "--out", str(tmp_path), *argv]) == 2
    assert message in capsys.readouterr().err


def test_out_must_be_a_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "file"
    target.write_text("x")
    assert main(["reproduce", "conf", "--quick", "--out", str(target)]) == 2
    assert "is not a folder" in capsys.readouterr().err
