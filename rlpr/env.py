"""The Gymnasium id ``RLPRLab/Office-v0``: the robot in an office world, with raw lines or the
RLPR observation psi = (c1..c7, psi_r) for students' own agents.

Importing this module registers the id (Gymnasium 1.x has no plugin entry points any more:
something must import the registering module)::

    import gymnasium
    import rlpr.env  # noqa: F401  (registers RLPRLab/Office-v0)

    env = gymnasium.make("RLPRLab/Office-v0", observation="rlpr", rho=10)
    env = gymnasium.make("RLPRLab/Office-v0", observation="rlpr", reading="first-guess")

or, without the import, ``gymnasium.make("rlpr.env:RLPRLab/Office-v0", ...)`` (Gymnasium
imports the module named before the colon). ``sim/`` cannot register it: the RLPR observation
needs ``rlpr``'s kernels and ``sim`` never imports ``rlpr``. See docs/gymnasium.md.
"""

from __future__ import annotations

from typing import Any, Final, Literal

import gymnasium
import numpy as np
from gymnasium import spaces

from rlpr.kernels import rlpr_code
from rlpr.readings import DEFAULT_READING, get_reading
from rlpr.regions import VARIANTS, Variant, num_bits
from sim.config import SimConfig
from sim.env import RLPRNavEnv
from sim.world import World

ENV_ID = "RLPRLab/Office-v0"
"""The registered id: ``office`` (or ``world=``) under the default reading
(:data:`rlpr.readings.DEFAULT_READING`, or ``reading=``)."""
ObservationKind = Literal["lines", "rlpr"]
OBSERVATIONS: tuple[ObservationKind, ...] = ("lines", "rlpr")


class _Unset:
    """Marks a keyword argument not given (``rho=None`` means perfect lines, not "unset")."""

    def __repr__(self) -> str:
        return "UNSET"


UNSET: Final = _Unset()


class RLPRLabEnv(RLPRNavEnv):
    """:class:`sim.env.RLPRNavEnv` with a choice of observation (docs/gymnasium.md).

    ## Observation Space
    - ``observation="lines"`` (the default): the raw observation of :class:`RLPRNavEnv`,
      ``Dict(landmarks, lines, num_lines)``.
    - ``observation="rlpr"``: the paper's psi = (c1..c7, psi_r) (Eq. 1, or the split variant
      of Fig. 2c), ``Dict`` with ``landmarks``: ``MultiDiscrete([max_id + 2] * num_rays)``
      (0 = no landmark, else id + 1; one entry per scan) and ``psi_r``:
      ``MultiBinary(num_bits)`` (11 bits for ``eq1``, 13 for ``split``; entry k is bit k, in
      the order of ``rlpr.regions.bit_labels``). ``info["psi_r"]`` is the same bits as one
      integer (bit k = ``1 << k``), the code the project's own learners use.

    ## Arguments
    Those of :class:`RLPRNavEnv` (``world``: a shipped name or a world file; ``config``: a
    full :class:`SimConfig`; ``render_mode``; ``render_width``), plus ``observation``,
    ``variant`` (``"eq1"`` or ``"split"``), ``reading`` and shortcuts that override the
    simulator's fields: ``rho`` (None = perfect lines), ``sigma``, ``prolongation`` (m),
    ``escape_actions``.

    ``reading``: a name of :data:`rlpr.readings.READINGS` (default
    :data:`~rlpr.readings.DEFAULT_READING`); the simulator is
    ``get_reading(reading).sim(rho=..., sigma=..., prolongation=..., escape_actions=...)``
    and psi_r's near regions R9..R13 are the reading's ``near_depth`` deep. An unknown name
    is a ValueError naming the known ones. ``config`` replaces the reading's simulator as a
    whole (the shortcuts still override its fields; the near regions are the default
    reading's then): give ``config`` or ``reading``, not both (ValueError).
    """

    def __init__(
        self,
        world: str | World = "office",
        config: SimConfig | None = None,
        render_mode: str | None = None,
        render_width: int = 480,
        *,
        observation: ObservationKind = "lines",
        variant: Variant = "eq1",
        reading: str | None = None,
        rho: int | _Unset | None = UNSET,
        sigma: float | _Unset = UNSET,
        prolongation: float | _Unset = UNSET,
        escape_actions: bool | _Unset = UNSET,
    ) -> None:
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation: expected 'lines' or 'rlpr', got {observation!r}")
        if variant not in VARIANTS:
            raise ValueError(f"variant: expected 'eq1' or 'split', got {variant!r}")
        if config is not None and reading is not None:
            raise ValueError("give config= (a whole SimConfig) or reading= (a named reading), "
                             "not both")
        overrides = {name: value for name, value in (
            ("rho", rho), ("sigma", sigma), ("prolongation", prolongation),
            ("escape_actions", escape_actions)) if not isinstance(value, _Unset)}
        name = DEFAULT_READING if reading is None else reading
        if not isinstance(name, str):
            raise ValueError(f"reading: expected the name of a reading, got {name!r}")
        chosen = get_reading(name)  # ValueError naming the known readings
        own = config is not None
        # validated like any config: a bad value raises pydantic's ValueError naming the field
        if config is None:
            config = chosen.sim(**overrides)
        else:
            config = SimConfig.model_validate({**config.model_dump(), **overrides})
        super().__init__(world, config, render_mode, render_width)
        self.reading: str | None = None if own else name
        """The reading the simulator follows (None: a ``config`` of its own)."""
        self.near_depth: float = chosen.near_depth
        """Depth of psi_r's near regions R9..R13, m (the reading's)."""
        self.observation_kind: ObservationKind = observation
        self.variant: Variant = variant
        self._split = variant == "split"
        self._bits = num_bits(variant)
        if observation == "rlpr":
            raw = self.observation_space
            assert isinstance(raw, spaces.Dict)
            self.observation_space = spaces.Dict({
                "landmarks": raw["landmarks"],
                "psi_r": spaces.MultiBinary(self._bits),
            })

    def psi_r(self) -> int:
        """psi_r of the current observation, bit k = ``1 << k``."""
        sim = self._sim
        return int(rlpr_code(sim.buffers.lines, sim.num_lines, self._split,
                             self.config.robot_radius, self.near_depth))

    def _observation(self) -> dict[str, Any]:
        raw = super()._observation()
        if self.observation_kind == "lines":
            return raw
        code = self.psi_r()
        bits = (code >> np.arange(self._bits)) & 1
        return {"landmarks": raw["landmarks"], "psi_r": bits.astype(np.int8)}

    def _info(self) -> dict[str, Any]:
        info = super()._info()
        info["psi_r"] = self.psi_r()
        return info


def register() -> None:
    """Register :data:`ENV_ID` (once; importing this module does it)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="rlpr.env:RLPRLabEnv",
                           kwargs={"world": "office"})


register()
