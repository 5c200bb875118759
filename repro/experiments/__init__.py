"""One module per experiment of the paper, each holding its plan, its claims and its figures:
:mod:`.fig5` (fig5, fig5-prolong), :mod:`.fig6`, :mod:`.fig6_cause` (fig6-cause), :mod:`.fig7`,
:mod:`.fig8` (fig8, fig8-escape, eq5-office), :mod:`.eq5_cause` (eq5-cause), :mod:`.conf`,
:mod:`.transfer_init`;
with what they share to draw (:mod:`.figures`) and to tabulate (:mod:`.tables`).

May import ``repro``'s base modules (plans, data, claims, sweep, configs), ``rlpr`` and ``sim``.
"""
