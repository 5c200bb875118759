"""Every experiment of ``rlpr-lab reproduce``, in the order of the report."""

from __future__ import annotations

import dataclasses

from repro.experiments import conf, eq5_cause, fig5, fig6, fig6_cause, fig7, fig8, transfer_init
from repro.plans import Experiment, Plan, Scale, Setup
from rlpr.readings import DEFAULT_READING

REGISTRY: dict[str, Experiment] = {
    e.name: e for module in (fig5, fig6, fig6_cause, fig7, fig8, eq5_cause, conf,
                                   transfer_init)
    for e in module.EXPERIMENTS}
EXPERIMENTS = tuple(REGISTRY)  # fig5, fig5-prolong, fig6, fig6-cause, fig7, fig8, fig8-escape,
# eq5-office, eq5-cause, conf, transfer-init


def plans(scale: Scale, reading: str = DEFAULT_READING) -> dict[str, Plan]:
    """Every experiment's plan at ``scale`` under the named reading, in report order
    (ValueError naming the known readings for an unknown one)."""
    setup = Setup.of(scale, reading)
    return {name: dataclasses.replace(REGISTRY[name].plan(setup), reading=reading)
            for name in EXPERIMENTS}
