"""Every experiment of ``rlpr-lab reproduce``, in the order of the report."""

from __future__ import annotations

from rlpr.experiments import conf, fig5, fig6, fig7, fig8, transfer_init
from rlpr.experiments.plans import Experiment, Plan, Scale

REGISTRY: dict[str, Experiment] = {
    e.name: e for module in (fig5, fig6, fig7, fig8, conf, transfer_init)
    for e in module.EXPERIMENTS}
EXPERIMENTS = tuple(REGISTRY)  # fig5, fig5-prolong, fig6, fig7, fig8, fig8-escape, eq5-office,
# conf, transfer-init


def plans(scale: Scale) -> dict[str, Plan]:
    """Every experiment's plan at ``scale``, in report order."""
    return {name: REGISTRY[name].plan(scale) for name in EXPERIMENTS}
