"""Links that carry a scene (app.web.teaching.links): what "Copy link" writes opens the same
scene again, and a bad or stale link names every problem before anything changes. The browser
test (tests/browser/test_links.py) opens them in Chromium."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from app.web.session.session import Session
from app.web.session.setup import Noise, Setup, Views
from app.web.session.world_view import load_world_view
from app.web.teaching.links import LinkError, SceneLink, Shown, make_link, read_link

NAMES = dict(worlds=["office", "loop", "floor"], policies=["office-grlpr", "office-eq5-split"],
             readings=["calibrated", "first-guess"], lessons={"1-regions": 5, "2-noise": 5})


def read(link: str) -> SceneLink:
    return read_link(link, **NAMES)  # type: ignore[arg-type]


def problems(link: str) -> list[str]:
    with pytest.raises(LinkError) as error:
        read(link)
    return error.value.problems


def test_a_lesson_step_from_a_slide() -> None:
    assert read("/?lesson=1-regions&step=3") == SceneLink(Setup(), None, "1-regions", 2)
    assert read("http://lab.example:8000/?lesson=2-noise").step == 0


def test_a_full_link_gives_the_setup_it_names() -> None:
    link = read("?world=loop&reading=first-guess&rho=10&prolong=0.05&sigma=0.8&policy=new&"
                "variant=split&grlpr=1&learning=0&pose=3.5,4,-90&views=regions,qmap&"
                "qheading=45&bit=6")
    assert link.reading == "first-guess" and link.lesson is None
    assert link.setup == Setup(
        world="loop", noise=Noise(rho=10, prolongation=0.05, sigma=0.8), policy="new",
        variant="split", grlpr=True, learning=False, pose=(3.5, 4.0, -90.0),
        views=Views(regions=True, labels=False, q_map=True, q_map_heading=45, traces=False),
        explain_bit=6)
    assert read("?rho=none").setup.noise == Noise()  # perfect lines, the rest default
    assert read("?tau=wall").setup.tau_prime == "wall"


def test_every_problem_of_a_link_is_named_at_once() -> None:
    found = problems("?world=ofice&rhoo=3&policy=best&pose=1,2&views=regions,map&"
                     "lesson=1-regions&step=9&grlpr=yes&sigma=2")
    assert found[0] == ("'rhoo': not a key of a link (did you mean 'rho'?); the keys: world, "
                        "reading, rho, prolong, sigma, tau, policy, variant, grlpr, learning, "
                        "pose, views, qheading, bit, lesson, step")
    assert found[1] == ("world 'ofice': not on this server (did you mean 'office'?) (it has: "
                        "office, loop, floor)")
    assert found[2].startswith("policy 'best': not on this server (it has: new, office-grlpr")
    assert "step '9': lesson '1-regions' has steps 1 to 5" in found
    assert any(p.startswith("sigma: Input should be less than or equal to 1") for p in found)
    assert "grlpr: expected 0 or 1, found 'yes'" in found
    assert "pose: expected x,y,heading (m, m, degrees), found '1,2'" in found
    assert any(p.startswith("views: 'map' not a view") for p in found)
    assert len(found) == 8


@pytest.mark.parametrize(("link", "message"), [
    ("?rho=-3", "rho: expected 0..40 or none, found '-3'"),
    ("?rho=41", "rho: Input should be less than or equal to 40"),
    ("?pose=1,2,nan", "pose: expected a number, found 'nan'"),
    ("?step=2", "step: only with 'lesson'"),
    ("?world=office&world=loop", "'world': given twice"),
    ("?variant=eq2", "variant: Input should be 'eq1' or 'split'"),
    ("?tau=walls", "tau: Input should be 'piece' or 'wall'"),
    ("?bit=99", "bit: expected a bit 0..10 (eq1) or 0..12 (split) or 'off'"),
    ("?qheading=500", "qheading: expected -180..180 degrees, found 500"),
    ("?lesson=9-gone", "lesson '9-gone': not on this server (it has: 1-regions, 2-noise)"),
    ("?=&&x", "not a link of this page"),
    ("?" + "a=1&" * 40, "not a link of this page"),
    ("?world=" + "x" * 3000, "longer than 2000 characters"),
])
def test_a_bad_or_stale_link_says_what_is_wrong(link: str, message: str) -> None:
    assert any(message in problem for problem in problems(link)), problems(link)


@pytest.fixture
def session() -> Iterator[Session]:
    session = Session("links", load_world_view("office"), seed=1)
    session.start()
    try:
        yield session
    finally:
        session.close()


def test_copy_link_then_open_gives_the_same_scene(session: Session) -> None:
    state = session.state
    views = Views(regions=True, labels=False, q_map=True, q_map_heading=-45, traces=True)
    shown = Shown(views, explain_bit=3, policy="office-grlpr", lesson=("2-noise", 3))
    link, notes = make_link(state, shown, NAMES["worlds"])
    assert notes == []
    x, y, theta = state.pose
    opened = read(link)
    assert opened.reading == state.reading and (opened.lesson, opened.step) == ("2-noise", 3)
    setup = opened.setup
    assert setup.world == "office" and setup.policy == "office-grlpr"
    assert setup.noise == Noise(rho=state.sim.rho, prolongation=state.sim.prolongation,
                                sigma=state.sim.sigma)
    assert setup.pose == pytest.approx((x, y, math.degrees(theta)), abs=1e-3)
    assert setup.views == views and setup.explain_bit == 3 and setup.learning == state.learning


def test_what_lives_in_one_tab_only_is_left_out_and_said(session: Session) -> None:
    state = session.state
    link, notes = make_link(state, Shown(Views()), ["loop"])
    assert "world=" not in link and "policy=" not in link
    assert notes[0].startswith("the world 'office' is not saved on the server")
    assert notes[1].startswith(f"the policy ({state.policy}) lives in this tab only")
    new, _ = make_link(state, Shown(Views(), policy="new"), ["office"])
    assert f"policy=new&variant={state.variant}&grlpr=" in new
