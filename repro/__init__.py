"""The paper's reproduction (``rlpr-lab reproduce``): plans, jobs, the sweep, the report, the
calibration study and the demo policies.

The paper's method lives in ``rlpr/`` (regions, kernels, Q(lambda), transfer, training); this
package is the machinery that re-runs its experiments with it. Its parts, from the bottom up:

- :mod:`.sweep`: jobs, keys, the executor (process pool or Dask), resuming from the folder;
- :mod:`.jobs`: the training and evaluation jobs and their configs;
- :mod:`.plans`: scale, series, evaluations, an experiment's jobs and their expected cost;
- :mod:`.data` and :mod:`.claims`: reading what the jobs wrote, judging it;
- :mod:`.experiments`: one module per experiment (its plan, claims and figures), with the
  figures and tables they share; :mod:`.registry` lists them;
- :mod:`.report`: figures, tables and REPORT.md, with the measured causes of differences;
  :mod:`.diagnostics` measures how line noise changes psi_r;
- :mod:`.calibration`: the study that chooses the default reading;
- :mod:`.demo_policies`: training, transferring and measuring the shipped demo policies.

May import ``rlpr`` and ``sim`` only (the web app and the CLI sit above it).
``docs/reproduce.md`` describes every experiment.
"""

from repro.plans import FULL, QUICK, Plan, Scale, jobs_for
from repro.registry import EXPERIMENTS, plans
from repro.report import write_report
from repro.sweep import SweepError, SweepResult, open_executor, read_done, run_sweep

__all__ = ["EXPERIMENTS", "FULL", "QUICK", "Plan", "Scale", "SweepError", "SweepResult",
           "jobs_for", "open_executor", "plans", "read_done", "run_sweep", "write_report"]
