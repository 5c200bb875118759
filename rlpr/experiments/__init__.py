"""The paper's experiments (``rlpr-lab reproduce``): plans, jobs, the sweep, the report.

The paper's method lives in ``rlpr/`` (regions, kernels, Q(lambda), transfer, training); this
package is the machinery that re-runs its experiments with it. Its parts, from the bottom up:

- :mod:`.sweep`: jobs, keys, the executor (process pool or Dask), resuming from the folder;
- :mod:`.jobs`: the training and evaluation jobs and their configs;
- :mod:`.plans`: scale, series, evaluations, an experiment's jobs and their expected cost;
- :mod:`.data` and :mod:`.tables`: reading what the jobs wrote, the CSV tables;
- :mod:`.claims` and :mod:`.figures`: what the experiments share to judge and to draw;
- one module per experiment, holding its plan, its claims and its figures: :mod:`.fig5`
  (fig5, fig5-prolong), :mod:`.fig6`, :mod:`.fig7`, :mod:`.fig8` (fig8, fig8-escape,
  eq5-office), :mod:`.conf`, :mod:`.transfer_init`; :mod:`.registry` lists them;
- :mod:`.report`: figures, tables and REPORT.md, with the measured causes of differences;
- :mod:`.calibration`: the study that chooses the default reading.

``docs/reproduce.md`` describes every experiment.
"""

from rlpr.experiments.plans import FULL, QUICK, Plan, Scale, jobs_for
from rlpr.experiments.registry import EXPERIMENTS, plans
from rlpr.experiments.report import write_report
from rlpr.experiments.sweep import SweepError, SweepResult, open_executor, read_done, run_sweep

__all__ = ["EXPERIMENTS", "FULL", "QUICK", "Plan", "Scale", "SweepError", "SweepResult",
           "jobs_for", "open_executor", "plans", "read_done", "run_sweep", "write_report"]
