"""The RLPR regions R1..R13 around the robot, as data.

Our reading of Frommberger's Fig. 2 (the figure itself is missing from our copy of the paper;
see ``docs/rlpr.md`` and ``shared/notes/rlpr-from-the-paper.md``, "Region layout [choice]").

Everything is in the **robot frame**: origin at the robot centre, +y along the heading, +x to
the robot's right. The Direction Relation Matrix cuts the plane with the robot's bounding box
``[-r, r]^2`` into the box and eight regions, in circular order

    R1 back-right, R2 right, R3 front-right, R4 front, R5 front-left, R6 left, R7 back-left,
    R8 back,

unbounded, and cut here at :attr:`RegionConfig.outer_extent` so that they are polygons. The near
regions R9..R13 are the parts of R2, R3, R4, R5, R6 that reach at most ``near_depth`` beyond the
box. The split variant (Fig. 2c) cuts R3 and R5 along the 45-degree rays from the box corners
into R3a (next to R2), R3b (next to R4), R5b (next to R4) and R5a (next to R6).

All regions are **closed** sets: a segment that touches a region intersects it.

The polygons returned by :func:`regions` are the single source of the layout: the shapely
reference (``rlpr/reference.py``) builds its regions from them, the docs figure draws them and
the web visualiser sends them to the browser. The numba kernel (``rlpr/kernels.py``) uses the
same two numbers ``(box_half_size, near_depth)`` and is checked against the reference.

Bits of psi_r (``bit k`` is ``1 << k``), see :func:`bit_labels`:

* ``"eq1"``, Eq. (1): bits 0..5 = tau'(R1)..tau'(R6), bits 6..10 = tau(R9)..tau(R13).
* ``"split"``: bits 0..7 = tau' over the ring (R1, R2, R3a, R3b, R4, R5b, R5a, R6, R7, R8) for
  the pairs (ring[k+1] -> ring[k]), k = 0..7; bits 8..12 = tau(R9)..tau(R13).

tau'(i) is "a single detected segment intersects both R(i+1) and R(i)". Every such pair of
neighbours has a convex union, so this is the same as "the segment meets the common boundary
of the two regions" (see :func:`boundary_segments`), which is what the kernel tests.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

if TYPE_CHECKING:
    from matplotlib.axes import Axes

Variant = Literal["eq1", "split"]
VARIANTS: tuple[Variant, ...] = get_args(Variant)
TauPrime = Literal["piece", "wall"]
"""How tau' is computed. ``"piece"``: the paper's Eq. (1), one single detected piece meets
both R(i+1) and R(i). ``"wall"``: [what-if, not the paper's] the pieces of one wall together
meet both (``rlpr.kernels.rlpr_code_by_wall``): under hole noise a set tau' bit turns off
exactly when a hole covers the crossing point of its border, and "wall" removes just these
flips, to measure what they cost (``rlpr-lab reproduce eq5-cause``)."""
TAU_PRIME_MODES: tuple[TauPrime, ...] = get_args(TauPrime)
RegionKind = Literal["ring", "near"]

Point = tuple[float, float]

RING_EQ1 = ("R1", "R2", "R3", "R4", "R5", "R6", "R7", "R8")
RING_SPLIT = ("R1", "R2", "R3a", "R3b", "R4", "R5b", "R5a", "R6", "R7", "R8")
NEAR = ("R9", "R10", "R11", "R12", "R13")
NEAR_PARENT = {"R9": "R2", "R10": "R3", "R11": "R4", "R12": "R5", "R13": "R6"}
DESCRIPTIONS = {
    "R1": "back-right", "R2": "right", "R3": "front-right", "R4": "front",
    "R5": "front-left", "R6": "left", "R7": "back-left", "R8": "back",
    "R3a": "front-right, lower half (next to R2)", "R3b": "front-right, upper half (next to R4)",
    "R5b": "front-left, upper half (next to R4)", "R5a": "front-left, lower half (next to R6)",
    "R9": "near right", "R10": "near front-right", "R11": "near front",
    "R12": "near front-left", "R13": "near left",
}  # fmt: skip


DEFAULT_NEAR_DEPTH = 0.7
"""[choice; range 0.25-0.75 m; calibrated 0.7, first guess 0.5] How far R9..R13 reach beyond
the robot's box by default, m (the default reading's; ``rlpr/readings.py``)."""


class RegionConfig(BaseModel):
    """Size of the RLPR regions (metres, robot frame)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    box_half_size: float = Field(
        0.25,
        gt=0,
        le=5,
        description="[paper: the robot's bounding box] Half side r of the box [-r, r]^2 that "
        "the Direction Relation Matrix is built on; the robot radius, m.",
    )
    near_depth: float = Field(
        DEFAULT_NEAR_DEPTH,
        gt=0,
        le=10,
        description="[choice] How far the near regions R9..R13 reach beyond the box, m. The "
        "paper only says they are bounded and in the immediate vicinity.",
    )
    outer_extent: float = Field(
        4.0,
        gt=0,
        le=1000,
        description="[choice: the line range] Where the unbounded regions R1..R8 are cut to "
        "give polygons (|x|, |y| <= outer_extent), m. Only drawing and the reference use it; "
        "the kernel's regions are unbounded. Must exceed box_half_size + near_depth.",
    )

    def model_post_init(self, _context: object) -> None:
        if self.outer_extent <= self.box_half_size + self.near_depth:
            raise ValueError(
                f"outer_extent must exceed box_half_size + near_depth = "
                f"{self.box_half_size + self.near_depth}, got {self.outer_extent}"
            )


@dataclass(frozen=True)
class Region:
    """One region: a convex polygon in the robot frame (counter-clockwise vertices)."""

    name: str
    kind: RegionKind
    vertices: tuple[Point, ...]
    description: str

    def as_array(self) -> np.ndarray:
        """The vertices as a ``(k, 2)`` float64 array."""
        return np.asarray(self.vertices, dtype=np.float64)


def _rect(x0: float, x1: float, y0: float, y1: float) -> tuple[Point, ...]:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _polygons(variant: Variant, config: RegionConfig) -> dict[str, tuple[Point, ...]]:
    r, d, e = config.box_half_size, config.near_depth, config.outer_extent
    polys = {
        "R1": _rect(r, e, -e, -r),
        "R2": _rect(r, e, -r, r),
        "R3": _rect(r, e, r, e),
        "R4": _rect(-r, r, r, e),
        "R5": _rect(-e, -r, r, e),
        "R6": _rect(-e, -r, -r, r),
        "R7": _rect(-e, -r, -e, -r),
        "R8": _rect(-r, r, -e, -r),
        "R9": _rect(r, r + d, -r, r),
        "R10": _rect(r, r + d, r, r + d),
        "R11": _rect(-r, r, r, r + d),
        "R12": _rect(-r - d, -r, r, r + d),
        "R13": _rect(-r - d, -r, -r, r),
    }
    if variant == "split":
        polys["R3a"] = ((r, r), (e, r), (e, e))
        polys["R3b"] = ((r, r), (e, e), (r, e))
        polys["R5b"] = ((-r, r), (-r, e), (-e, e))
        polys["R5a"] = ((-r, r), (-e, e), (-e, r))
    return polys


def ring_names(variant: Variant) -> tuple[str, ...]:
    """The ring regions in circular order: back-right, right, front-right, front, front-left,
    left, back-left, back."""
    _check_variant(variant)
    return RING_SPLIT if variant == "split" else RING_EQ1


def tau_prime_pairs(variant: Variant) -> list[tuple[str, str]]:
    """The (R(i+1), R(i)) pairs of the tau' bits, in bit order (the two pairs that touch the
    back, R8 -> R7 and R1 -> R8, are dropped: the robot does not move backwards)."""
    ring = ring_names(variant)
    return [(ring[k + 1], ring[k]) for k in range(len(ring) - 2)]


def regions(variant: Variant = "eq1", config: RegionConfig | None = None) -> list[Region]:
    """All regions of ``variant``: the ring in circular order, then R9..R13."""
    config = config or RegionConfig()
    polys = _polygons(variant, config)
    out = [Region(n, "ring", polys[n], DESCRIPTIONS[n]) for n in ring_names(variant)]
    out += [Region(n, "near", polys[n], DESCRIPTIONS[n]) for n in NEAR]
    return out


def bit_labels(variant: Variant = "eq1") -> list[str]:
    """Name of every psi_r bit in bit order, e.g. ``"tau'(R1)"``, ..., ``"tau(R13)"``.

    For the split variant a tau' bit is named after the region it points into (``tau'(R3a)``
    is R3b -> R3a, ``tau'(R5b)`` is R5a -> R5b)."""
    return [f"tau'({into})" for _, into in tau_prime_pairs(variant)] + [f"tau({n})" for n in NEAR]


def num_bits(variant: Variant = "eq1") -> int:
    """Length of psi_r: 11 for Eq. (1), 13 for the split variant."""
    return len(bit_labels(variant))


def num_tau_prime_bits(variant: Variant = "eq1") -> int:
    """How many of the low bits of psi_r are tau' bits (the rest are tau(R9)..tau(R13))."""
    return len(tau_prime_pairs(variant))


def boundary_segments(variant: Variant = "eq1", config: RegionConfig | None = None) -> np.ndarray:
    """The common edge of each tau' pair, in bit order, as ``(k, 4)`` rows ``(x0, y0, x1, y1)``
    from the box corner outwards, derived from the polygons (shared vertices).

    A segment sets tau' of a pair exactly when it meets this edge (cut at the outer extent)."""
    config = config or RegionConfig()
    polys = _polygons(variant, config)
    rows = []
    for a, b in tau_prime_pairs(variant):
        shared = [p for p in polys[a] if p in polys[b]]
        if len(shared) != 2:
            raise AssertionError(f"{a} and {b} share {len(shared)} vertices, expected 2")
        shared.sort(key=lambda p: abs(p[0]) + abs(p[1]))
        rows.append((*shared[0], *shared[1]))
    return np.asarray(rows, dtype=np.float64)


def mirror_permutation(variant: Variant = "eq1") -> list[int]:
    """Where each bit goes when the scene is mirrored left-right (x -> -x): ``perm[k]`` is the
    bit that bit ``k`` becomes (tau'(R1) <-> tau'(R6), tau(R9) <-> tau(R13), ...)."""
    t = num_tau_prime_bits(variant)
    n = len(NEAR)
    return [t - 1 - k for k in range(t)] + [t + n - 1 - k for k in range(n)]


def _check_variant(variant: str) -> None:
    if variant not in VARIANTS:
        raise ValueError(f"variant: expected one of {VARIANTS}, got {variant!r}")


def plot_regions(
    variant: Variant, ax: Axes, config: RegionConfig | None = None, *, labels: bool = True
) -> None:
    """Draw the regions of ``variant`` on ``ax``: ring regions as outlines, near regions shaded,
    the tau' boundaries thick, the robot box and its heading arrow."""
    import matplotlib.patches as mpatches

    config = config or RegionConfig()
    r = config.box_half_size
    ring_colors = ("#e8eef7", "#f5f5f5")
    for i, reg in enumerate(r_ for r_ in regions(variant, config) if r_.kind == "ring"):
        ax.add_patch(
            mpatches.Polygon(reg.as_array(), closed=True, facecolor=ring_colors[i % 2],
                             edgecolor="#7a869a", linewidth=0.8)
        )  # fmt: skip
    for reg in regions(variant, config):
        if reg.kind == "near":
            ax.add_patch(
                mpatches.Polygon(reg.as_array(), closed=True, facecolor="#f6c177",
                                 edgecolor="#b86b00", linewidth=1.0, alpha=0.85)
            )  # fmt: skip
    for x0, y0, x1, y1 in boundary_segments(variant, config):
        ax.plot([x0, x1], [y0, y1], color="#c0392b", linewidth=2.2, solid_capstyle="butt")
    ax.add_patch(mpatches.Rectangle((-r, -r), 2 * r, 2 * r, facecolor="#34495e", edgecolor="black"))
    ax.add_patch(mpatches.Circle((0, 0), r, facecolor="#95a5a6", edgecolor="black", lw=0.8))
    ax.annotate("", xy=(0, 0.8 * r), xytext=(0, -0.5 * r),
                arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.5})  # fmt: skip
    if labels:
        _label_regions(variant, ax, config)
    e = config.outer_extent
    ax.set_xlim(-e, e)
    ax.set_ylim(-e, e)
    ax.set_aspect("equal")
    ax.set_xlabel("x (robot's right), m")
    ax.set_ylabel("y (heading), m")


def _label_regions(variant: Variant, ax: Axes, config: RegionConfig) -> None:
    r, d, e = config.box_half_size, config.near_depth, config.outer_extent
    for reg in regions(variant, config):
        pts = reg.as_array()
        if reg.kind == "near":
            cx, cy = pts.mean(axis=0)
            if variant == "split" and reg.name in ("R10", "R12"):  # off the diagonal boundary
                cx, cy = cx + np.sign(cx) * 0.2 * d, cy - 0.2 * d
            ax.text(cx, cy, reg.name, ha="center", va="center", fontsize=8, fontweight="bold")
            continue
        # Label ring regions in their outer part, away from the near regions.
        far = r + d + 0.5 * (e - r - d)
        cx, cy = pts.mean(axis=0)
        sx, sy = np.sign(round(cx, 9)), np.sign(round(cy, 9))
        if reg.name in ("R3a", "R5a"):
            cx, cy = sx * far, (r + d + far) / 2 * 0.75 + 0.1
        elif reg.name in ("R3b", "R5b"):
            cx, cy = sx * (r + d + far) / 2 * 0.75 + sx * 0.1, far
        else:
            cx = sx * far if sx else 0.0
            cy = sy * far if sy else 0.0
        ax.text(cx, cy, f"{reg.name}\n{reg.description.split(',')[0]}", ha="center",
                va="center", fontsize=8)  # fmt: skip
    for k, (x0, y0, x1, y1) in enumerate(boundary_segments(variant, config)):
        f = 0.9
        ax.text(x0 + f * (x1 - x0), y0 + f * (y1 - y0), f"{k}", color="#c0392b", fontsize=7,
                ha="center", va="center", bbox={"boxstyle": "circle,pad=0.15", "fc": "white",
                                                "ec": "#c0392b", "lw": 0.6})  # fmt: skip


def save_figure(path: str, config: RegionConfig | None = None) -> None:
    """Write the docs figure: both variants side by side (regenerate with
    ``python -m rlpr.regions docs/regions.png``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    config = config or RegionConfig(outer_extent=1.6)
    fig, axes = plt.subplots(1, 2, figsize=(11, 6.2), layout="constrained")
    for ax, variant, title in zip(
        axes, VARIANTS, ("Eq. (1): 11 bits", "split variant (Fig. 2c): 13 bits"), strict=True
    ):
        plot_regions(variant, ax, config)
        ax.set_title(title)
    fig.suptitle(
        f"RLPR regions in the robot frame (box r = {config.box_half_size} m, near depth "
        f"{config.near_depth} m; ring regions drawn cut at {config.outer_extent} m).\n"
        "Shaded: near regions (tau bits). Red: boundaries whose crossing sets a tau' bit "
        "(number = bit).",
        fontsize=9,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    save_figure(sys.argv[1] if len(sys.argv) > 1 else "docs/regions.png")
