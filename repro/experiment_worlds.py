"""The worlds of the experiments: where the sources learn and where their policies go."""

from __future__ import annotations

from sim.worldgen import OFFICE_LIKE as OFFICE_LIKE  # loop, wing, annex

SOURCE_WORLD = "office"  # [paper] the training world of every source run (Fig. 1)
STRESS_WORLD = "floor"  # Section 5.3's hard cases: reported, not aimed at
TARGETS = (*OFFICE_LIKE, STRESS_WORLD)  # the unknown worlds of Figs. 7 and 8
"""The office-like transfer targets (plain buildings of the kind the paper transfers to, on
which the transfer claims are judged) and the stress world."""
