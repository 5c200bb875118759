"""One-click demos: each sets world, noise, policy, views and speed (a
:class:`~app.web.session.setup.Setup`) and plays. The policies are the shipped ones of
``demos/`` (``rlpr-lab demo build``); what they measured comes from its manifest.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.web.session.setup import Noise, Setup, Views
from repro.demo_policies import DEMOS_DIR, Manifest, Measure, load_manifest


@dataclass(frozen=True)
class Demo:
    """A demo: its button's label, what it shows, its setup, the measurement to quote."""

    slug: str  # for /?demo=<slug>
    label: str
    text: str
    setup: Setup
    quote: tuple[str, Measure] | None = None  # (policy, measure) from the manifest


_VIEWS = Views(regions=True, labels=True)

DEMOS: tuple[Demo, ...] = (
    Demo(
        "trained", "Trained robot in office",
        "A GRLPR robot trained in office (Section 4, perfect lines) drives greedily to the "
        "goal. Watch psi_r's regions light up as walls come near.",
        Setup(world="office", noise=Noise(), policy="office-grlpr", learning=False,
              speed=15, views=_VIEWS, explain_bit="off", companion="none", play=True),
        ("office-grlpr", Measure(world="office"))),
    Demo(
        "noise", "Trained at rho = 10: psi flips",
        "The same task with line noise rho = 10 (Fig. 5): holes in the detected walls flip "
        "bits of psi_r from step to step (the chips under 'What the robot sees'), yet the "
        "robot trained under that noise gets there. Slow, to see the flips.",
        Setup(world="office", noise=Noise(rho=10), policy="office-grlpr-rho10",
              learning=False, speed=4, views=_VIEWS, explain_bit="off", companion="none",
              play=True),
        ("office-grlpr-rho10", Measure(world="office", rho=10))),
    Demo(
        "scratch", "Learning from scratch, flat out",
        "An empty GRLPR learner in office, Watkins' Q(lambda) with epsilon-greedy "
        "exploration, as fast as the machine goes. The live curve below shows the share of "
        "its episodes that reach the goal, per 100 episodes.",
        Setup(world="office", noise=Noise(), policy="new", variant="eq1", grlpr=True,
              learning=True, speed="max", views=_VIEWS, explain_bit="off",
              companion="none", play=True)),
    Demo(
        "eq5", "Eq. (5) transfer to an unknown world",
        "A tabular policy learned in office, transferred by Eq. (5) to psi_r alone (Section "
        "5.2), drives in loop, an office-like building it has never seen, where the paper's "
        "claim is judged: no goal for it there, it wanders.",
        Setup(world="loop", noise=Noise(), policy="office-eq5-split", learning=False,
              speed=15, views=_VIEWS, explain_bit="off", companion="none", play=True),
        ("office-eq5-split", Measure(world="loop", mode="wander", runs=100))),
    Demo(
        "adhoc-vs-eq5", "Ad-hoc GRLPR next to Eq. (5), stress world",
        "Two robots in floor, the stress world of Section 5.3's hard cases (not office-like: "
        "most runs of both collide there): dark, a GRLPR policy from office as it is (ad-hoc "
        "transfer, Section 5.1); orange, the Eq. (5) policy (Section 5.2). Their collisions "
        "are counted below.",
        Setup(world="floor", noise=Noise(), policy="office-grlpr-split", learning=False,
              speed=15, views=_VIEWS, explain_bit="off", companion="office-eq5-split",
              play=True),
        ("office-grlpr-split", Measure(world="floor", mode="wander", runs=100))),
    Demo(
        "q-map", "Q map of the trained robot",
        "Where the trained robot would go: the greedy action at every place of office for a "
        "robot heading north (Teaching views, Q map).",
        Setup(world="office", noise=Noise(), policy="office-grlpr", learning=False,
              speed=10, views=Views(regions=False, labels=False, q_map=True,
                                    q_map_heading=90), explain_bit="off", companion="none",
              play=True)),
)


def demo(slug: str) -> Demo:
    for d in DEMOS:
        if d.slug == slug:
            return d
    raise ValueError(f"no demo {slug!r} (demos: {', '.join(d.slug for d in DEMOS)})")


def quoted(demo: Demo, manifest: Manifest | None = None) -> str:
    """What the manifest measured for the demo's policy, as one sentence ('' if none)."""
    if demo.quote is None:
        return ""
    name, wanted = demo.quote
    try:
        entry = (manifest or load_manifest(DEMOS_DIR)).entry(name)
    except ValueError:
        return ""
    for m in entry.measurements:
        if m.measure == wanted:
            noise = "perfect lines" if wanted.rho is None else f"rho = {wanted.rho}"
            if wanted.mode == "goal":
                return (f"Measured ({wanted.runs} greedy runs from office's test starts, "
                        f"{noise}): {m.success_rate:.0%} reach the goal, "
                        f"{m.collision_rate:.0%} collide.")
            return (f"Measured ({wanted.runs} greedy 1,000-step runs in {wanted.world}, "
                    f"{noise}): {m.collision_rate:.0%} collide.")
    return ""
