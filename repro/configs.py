"""The configs of the jobs of ``rlpr-lab reproduce``: what a key hashes.

A run's config names its *reading* (every value of a :class:`~rlpr.readings.Reading`, the
numbers the paper does not state) and, apart from it, only the experiment's own settings
(:class:`TrainSettings`: episodes, variant, GRLPR or tabular, line noise, landmark
reliability, prolongation, escape actions). The training job builds the full
:class:`~rlpr.training.TrainConfig` from both (:meth:`RunConfig.train_config`) and records it
in ``config.json`` and the policy's meta. So the key (a hash of the run config and the seed)
changes with the reading and the settings, and with nothing else: two readings share one
folder without clashing, and a new config field with a default leaves every key as it was.
"""

from __future__ import annotations

from typing import Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializerFunctionWrapHandler,
    field_validator,
    model_serializer,
)

from rlpr.readings import Reading
from rlpr.regions import TauPrime, Variant
from rlpr.training import TrainConfig

METHODS = {"adhoc": "ad-hoc GRLPR", "vote": "Eq. (5)", "weighted": "Eq. (2)"}


class SimSettings(BaseModel):
    """The simulator fields an experiment varies; every other one comes from the reading."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    rho: int | None = Field(None, ge=0, le=100, description="[paper] Line noise in training; None: perfect lines.")
    sigma: float = Field(1.0, ge=0, le=1, description="[paper] Landmark reliability (Fig. 6).")
    prolongation: float = Field(0.0, ge=0, le=1, description="[paper] Lengthening of each detected piece, m (Fig. 5 bottom).")
    escape_actions: bool = Field(False, description="[paper, Sect. 5.3] Spin in place and back up (fig8-escape).")


class LearnSettings(BaseModel):
    """The learner field an experiment varies; alpha, epsilon, ... are the paper's."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    grlpr: bool = Field(True, description="[paper] GRLPR (tile coding) or tabular Q(lambda).")


class TrainSettings(BaseModel):
    """An experiment's own settings of a training run (the seed is passed beside them)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    episodes: int = Field(ge=1, description="[paper] Training episodes.")
    test_every: int = Field(100, ge=1, description="[paper] Episodes between test blocks.")
    variant: Variant = Field("eq1", description="[paper] Eq. (1) or the split regions.")
    sim: SimSettings = Field(default_factory=SimSettings)
    learn: LearnSettings = Field(default_factory=LearnSettings)


class RunConfig(BaseModel):
    """The config of one training job (the seed is passed beside it)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    world: str = Field("office", description="[paper] Training world (Fig. 1).")
    reading: dict[str, Any] = Field(description="Every field of the Reading the run follows.")
    train: TrainSettings
    checkpoints: int = Field(5, ge=1, le=100, description="Evenly spaced checkpoints.")
    conf_every: int = Field(1_000, ge=1, description="Episodes between Conf(pi') rows.")
    init_from: str | None = Field(
        None, description="Key of a finished training job whose final policy, transferred by "
        "Eq. (5), initialises unseen observations (Section 5.2, end); None: learn from scratch.")

    @field_validator("reading")
    @classmethod
    def _complete_reading(cls, value: dict[str, Any]) -> dict[str, Any]:
        """Every field of a valid Reading, so the key hashes all of them."""
        return Reading.model_validate(value).model_dump(mode="json")

    @model_serializer(mode="wrap")
    def _without_unset_init(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """``init_from`` is in the dump (and the key) only when set."""
        data: dict[str, Any] = handler(self)
        if data.get("init_from") is None:
            data.pop("init_from", None)
        return data

    def train_config(self, seed: int) -> TrainConfig:
        """The full TrainConfig of the run: the reading's values and the run's settings."""
        reading = Reading.model_validate(self.reading)
        t = self.train
        return TrainConfig(episodes=t.episodes, test_every=t.test_every, seed=seed,
                           variant=t.variant, near_depth=reading.near_depth,
                           sim=reading.sim(**t.sim.model_dump()),
                           learn=reading.learn(grlpr=t.learn.grlpr))


class EvalJobConfig(BaseModel):
    """The config of one evaluation job of a finished run's checkpoint; the source's key
    holds its reading, and the evaluation runs under the source's simulator."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    source: str = Field(description="Key of the training job.")
    checkpoint: int = Field(ge=1, description="Episodes of the checkpoint.")
    method: str = Field(description="adhoc: the policy as it is; vote: Eq. (5); weighted: Eq. (2).")
    world: str = Field(description="Where the policy wanders.")
    rho: int | None = Field(None, description="Line noise in the target world (None: perfect).")
    runs: int = 32
    steps: int = 1_000
    trajectories: bool = False
    tau_prime: TauPrime = Field(
        "piece", description="How the policy's psi_r computes tau': 'piece' the paper's Eq. (1); "
        "'wall' [what-if, not the paper's] by wall identity (rlpr.regions.TauPrime, eq5-cause).")

    @model_serializer(mode="wrap")
    def _without_paper_tau_prime(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """``tau_prime`` is in the dump (and the key) only for the what-if, so every
        evaluation as the paper computes it keeps the key it had before the field existed."""
        data: dict[str, Any] = handler(self)
        if data.get("tau_prime") == "piece":
            data.pop("tau_prime", None)
        return data


def checkpoint_episodes(episodes: int, test_every: int, count: int) -> list[int]:
    """``count`` evenly spaced checkpoints, at test-block ends, the last at ``episodes``."""
    marks = set()
    for i in range(1, count + 1):
        blocks = -(-episodes * i // (count * test_every))  # ceil
        marks.add(min(episodes, blocks * test_every))
    return sorted(marks)
