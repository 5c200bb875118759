"""The region data of rlpr/regions.py: layout laws the kernel and the reference rely on."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from pydantic import ValidationError
from shapely.geometry import Polygon, box
from shapely.ops import unary_union

from rlpr.regions import (
    NEAR_PARENT,
    VARIANTS,
    RegionConfig,
    Variant,
    bit_labels,
    boundary_segments,
    mirror_permutation,
    num_bits,
    regions,
    tau_prime_pairs,
)

CONFIG = RegionConfig()


def _polys(variant: Variant, config: RegionConfig = CONFIG) -> dict[str, Polygon]:
    return {r.name: Polygon(r.vertices) for r in regions(variant, config)}


@pytest.mark.parametrize("variant", VARIANTS)
def test_ring_tiles_the_plane_outside_the_box(variant: Variant) -> None:
    polys = _polys(variant)
    ring = [p for r, p in zip(regions(variant), polys.values(), strict=True) if r.kind == "ring"]
    e, r = CONFIG.outer_extent, CONFIG.box_half_size
    assert all(p.is_valid and p.exterior.is_ccw for p in polys.values())
    assert unary_union(ring).equals(box(-e, -e, e, e).difference(box(-r, -r, r, r)))
    for a, b in itertools.combinations(ring, 2):
        assert a.intersection(b).area == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("variant", VARIANTS)
def test_near_regions_are_bounded_subsets_of_their_parents(variant: Variant) -> None:
    polys = _polys(variant)
    for near, parent in NEAR_PARENT.items():
        if variant == "split" and parent in ("R3", "R5"):
            whole = unary_union([polys[parent + "a"], polys[parent + "b"]])
        else:
            whole = polys[parent]
        assert whole.contains(polys[near])
        assert polys[near].area < whole.area
        minx, miny, maxx, maxy = polys[near].bounds
        reach = CONFIG.box_half_size + CONFIG.near_depth
        assert max(abs(minx), abs(maxx), maxy) == pytest.approx(reach)
        assert miny >= -CONFIG.box_half_size


@pytest.mark.parametrize("variant", VARIANTS)
def test_tau_prime_pairs_are_neighbours_with_a_convex_union(variant: Variant) -> None:
    # The kernel relies on it: "meets both" == "meets their common boundary".
    polys = _polys(variant)
    for outer, inner in tau_prime_pairs(variant):
        union = unary_union([polys[outer], polys[inner]])
        assert union.geom_type == "Polygon"
        assert union.convex_hull.area == pytest.approx(union.area)
        assert polys[outer].intersection(polys[inner]).length > 0


def test_directions_match_the_paper() -> None:
    # Fig. 3: R2 is right (+x), R4 is front (+y); the back pairs are not in psi_r.
    polys = _polys("eq1")
    assert polys["R2"].contains(Polygon([(1, 0), (1.1, 0), (1.1, 0.1)]).centroid)
    assert polys["R4"].centroid.y > 1 and abs(polys["R4"].centroid.x) < 1e-12
    pairs = tau_prime_pairs("eq1")
    assert ("R8", "R7") not in pairs and ("R1", "R8") not in pairs
    assert pairs[0] == ("R2", "R1") and pairs[-1] == ("R7", "R6")


def test_split_halves_are_cut_along_the_diagonals() -> None:
    polys = _polys("split")
    r = CONFIG.box_half_size
    assert polys["R3a"].contains(Polygon([(1.0, 0.5), (1.1, 0.5), (1.1, 0.6)]))
    assert polys["R3b"].contains(Polygon([(0.5, 1.0), (0.6, 1.0), (0.6, 1.1)]))
    assert polys["R5a"].contains(Polygon([(-1.0, 0.5), (-1.1, 0.5), (-1.1, 0.6)]))
    assert polys["R5b"].contains(Polygon([(-0.5, 1.0), (-0.6, 1.0), (-0.6, 1.1)]))
    assert polys["R3a"].intersection(polys["R3b"]).coords[:] in (
        [(r, r), (4.0, 4.0)],
        [(4.0, 4.0), (r, r)],
    )


def test_bits_and_labels() -> None:
    assert num_bits("eq1") == 11 and num_bits("split") == 13
    eq1 = bit_labels("eq1")
    assert eq1[:6] == [f"tau'(R{i})" for i in range(1, 7)]
    assert eq1[6:] == [f"tau(R{i})" for i in range(9, 14)]
    split = bit_labels("split")
    assert split[:8] == [f"tau'({n})" for n in ("R1", "R2", "R3a", "R3b", "R4", "R5b", "R5a", "R6")]
    assert split[8:] == eq1[6:]
    with pytest.raises(ValueError, match="variant"):
        bit_labels("eq2")  # type: ignore[arg-type]


@pytest.mark.parametrize("variant", VARIANTS)
def test_boundary_segments_leave_the_box_corners(variant: Variant) -> None:
    r = CONFIG.box_half_size
    segs = boundary_segments(variant)
    assert segs.shape == (len(tau_prime_pairs(variant)), 4)
    assert np.all(np.isin(np.abs(segs[:, :2]), [r]))
    assert np.all(np.max(np.abs(segs[:, 2:]), axis=1) == CONFIG.outer_extent)


@pytest.mark.parametrize("variant", VARIANTS)
def test_mirror_permutation_maps_region_names(variant: Variant) -> None:
    mirrored = {"R1": "R7", "R2": "R6", "R3": "R5", "R4": "R4", "R3a": "R5a", "R3b": "R5b",
                "R9": "R13", "R10": "R12", "R11": "R11"}  # fmt: skip
    mirrored |= {v: k for k, v in mirrored.items()}
    terms = [(a, b) for a, b in tau_prime_pairs(variant)] + [(n, n) for n in NEAR_PARENT]
    perm = mirror_permutation(variant)
    assert sorted(perm) == list(range(num_bits(variant)))
    for k, (a, b) in enumerate(terms):
        assert {mirrored[a], mirrored[b]} == set(terms[perm[k]])


def test_config_rejects_an_outer_extent_inside_the_near_regions() -> None:
    with pytest.raises(ValidationError, match="outer_extent"):
        RegionConfig(outer_extent=0.7)
    with pytest.raises(ValidationError):
        RegionConfig(near_depth=0)
