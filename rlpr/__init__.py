"""The paper's method: the RLPR representation, learners, transfer, evaluation. Knows nothing of
the web or of the reproduction (repro/).

The names to train, transfer and evaluate with, importable from ``rlpr`` itself (a worked
example: ``docs/library.md``)::

    from rlpr import TrainConfig, new_state, run_training, vote_transfer, policy_confidence

* the regions and psi_r: :class:`RegionConfig`, :data:`Variant`, :class:`Region`,
  :func:`boundary_segments`, :func:`bit_labels`, :func:`num_bits`, :func:`rlpr_code`
  (:mod:`rlpr.regions`, :mod:`rlpr.kernels`); the what-if tau' by wall identity, not the
  paper's: :data:`TauPrime`, :func:`rlpr_code_by_wall`. The region polygons are
  ``rlpr.regions.regions(variant, config)``: a package attribute of that name would hide the
  module ``rlpr.regions``;
* training (Section 4.1): :class:`TrainConfig` with its :class:`LearnConfig`,
  :func:`new_state`, :func:`run_training`, :func:`summary`, :func:`initialise_from_transfer`
  (:mod:`rlpr.training`, :mod:`rlpr.qlambda`); :func:`policy_meta` (:mod:`rlpr.runs`);
* transfer (Section 5.2): :func:`weighted_transfer` (Eq. 2), :func:`vote_transfer` (Eq. 5),
  :func:`observation_confidence` (Eq. 3), :func:`policy_confidence` (Eq. 4),
  :class:`TransferredPolicy` (:mod:`rlpr.transfer`);
* policy files: :class:`Policy`, :func:`load_policy`, :func:`save_policy`,
  :func:`load_transferred`, :func:`save_transferred` (:mod:`rlpr.policy`);
* evaluation: :class:`EvalConfig`, :func:`evaluate`, :class:`LoadedPolicy`,
  :func:`load_any_policy` (:mod:`rlpr.evaluation`);
* the readings of the paper's unstated numbers: :class:`Reading`, :func:`get_reading`
  (:mod:`rlpr.readings`).

The Gymnasium registration (``import rlpr.env``) is not imported here: it loads gymnasium.
"""

from rlpr.evaluation import EvalConfig, Evaluation, LoadedPolicy, evaluate, load_any_policy
from rlpr.kernels import rlpr_code, rlpr_code_by_wall
from rlpr.policy import Policy, load_policy, load_transferred, save_policy, save_transferred
from rlpr.qlambda import LearnConfig
from rlpr.readings import DEFAULT_READING, Reading, get_reading, reading_names
from rlpr.regions import (
    DEFAULT_NEAR_DEPTH,
    VARIANTS,
    Region,
    RegionConfig,
    TauPrime,
    Variant,
    bit_labels,
    boundary_segments,
    num_bits,
)
from rlpr.runs import policy_meta
from rlpr.training import (
    TestBlock,
    TrainConfig,
    TrainState,
    initialise_from_transfer,
    new_state,
    run_training,
    summary,
)
from rlpr.transfer import (
    TransferredPolicy,
    observation_confidence,
    policy_confidence,
    vote_transfer,
    weighted_transfer,
)

__all__ = [
    "DEFAULT_NEAR_DEPTH",
    "DEFAULT_READING",
    "VARIANTS",
    "EvalConfig",
    "Evaluation",
    "LearnConfig",
    "LoadedPolicy",
    "Policy",
    "Reading",
    "Region",
    "RegionConfig",
    "TauPrime",
    "TestBlock",
    "TrainConfig",
    "TrainState",
    "TransferredPolicy",
    "Variant",
    "bit_labels",
    "boundary_segments",
    "evaluate",
    "get_reading",
    "initialise_from_transfer",
    "load_any_policy",
    "load_policy",
    "load_transferred",
    "new_state",
    "num_bits",
    "observation_confidence",
    "policy_confidence",
    "policy_meta",
    "reading_names",
    "rlpr_code",
    "rlpr_code_by_wall",
    "run_training",
    "save_policy",
    "save_transferred",
    "summary",
    "vote_transfer",
    "weighted_transfer",
]
