"""Demos and lessons in a real Chromium, started from the landing page's menus as a lecturer
would: every demo sets its world, policy, speed and views and plays; every step of every
lesson shows its text and what it promises (world, lit regions, bits, the explained bit's
regions). One server and one browser for the module."""

from __future__ import annotations

import httpx
import pytest
from playwright.sync_api import BrowserContext, FrameLocator, Locator, Page, expect

from app.web.panel.controls import TAU_BY_WALL
from app.web.server.in_thread import LiveApp
from app.web.session.session import Session
from app.web.teaching.demos import DEMOS, Demo
from app.web.teaching.folders import TeachingPanel
from app.web.teaching.lessons import Lesson
from app.web.teaching.question import BITS_LABEL, CHECK, choice_label
from tests.support.browser import (
    newest_session,
    open_viewer,
    screenshot,
    sessions,
    state_of,
    wait_for,
)

pytestmark = pytest.mark.browser

state = state_of  # what /api/sessions says of a session


def teaching(module_live: LiveApp, session: Session) -> TeachingPanel:
    panel = module_live.context.hub.panel(session.id)
    assert panel is not None
    return panel.teaching


def pick(page: Page, menu: str, label: str) -> None:
    """Open the header's menu and pick ``label``, as a person would."""
    page.locator(f"#{menu} summary").click()
    page.locator(f"#{menu} li button", has_text=label).first.click()


def test_the_landing_page_offers_every_demo_and_lesson(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, _, _session = module_tab
    listed = httpx.get(f"{module_live.url}api/teaching", timeout=10).json()
    assert [d["slug"] for d in listed["demos"]] == [d.slug for d in DEMOS]
    assert len(listed["lessons"]) >= 5 and listed["problems"] == []
    page.locator("#demos summary").click()
    expect(page.locator("#demos li")).to_have_count(len(DEMOS))
    screenshot(page, "teaching-demos-menu")
    page.locator("#lessons summary").click()  # opening one menu closes the other
    expect(page.locator("#lessons li")).to_have_count(len(listed["lessons"]))
    assert [b.split("\n")[0] for b in page.locator("#lessons li button").all_inner_texts()] == [
        lesson["label"] for lesson in listed["lessons"]]
    page.locator("header h1").click()
    expect(page.locator("#lessons ul")).not_to_be_visible()


@pytest.mark.parametrize("demo", DEMOS, ids=[d.slug for d in DEMOS])
def test_each_demo_starts_from_the_landing_page(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session], demo: Demo
) -> None:
    page, viewer, session = module_tab
    setup = demo.setup
    pick(page, "demos", demo.label)
    expected_policy = "new learner" if setup.policy == "new" else str(setup.policy)
    now = wait_for(lambda: (s := state(module_live, session))["world"] == setup.world and
                   expected_policy in s["policy"] and s["playing"] and s, timeout=30,
                   what=f"demo {demo.slug} running")
    assert now["learning"] is setup.learning
    assert now["steps_per_second"] == setup.speed_steps()
    assert now["sim"]["rho"] == (setup.noise.rho if setup.noise else None)
    expect(viewer.get_by_text(demo.text[:40]).first).to_be_visible()
    view = module_live.context.hub.view(session.id)
    assert view is not None and setup.views is not None
    assert view.options.regions is setup.views.regions
    companion = teaching(module_live, session).companion
    if setup.companion not in (None, "none"):
        wait_for(lambda: companion.tally.episodes + len(companion._trail) > 1, timeout=30,
                 what="the orange robot driving")
        expect(viewer.get_by_text("Two robots in floor", exact=True)).to_be_visible(
            timeout=20_000)
    else:
        assert companion.name is None
    if demo.slug == "scratch":  # the live learner's curve fills
        curve = teaching(module_live, session).curve
        wait_for(lambda: len(curve.points) >= 1, timeout=120, what="a block of 100 episodes")
        expect(viewer.get_by_text("share per 100 episodes (learn mode)")).to_be_visible()
    if setup.views.q_map:
        wait_for(lambda: view.q_map._node is not None, timeout=30, what="the Q map")
    page.wait_for_timeout(1500)
    screenshot(page, f"demo-{demo.slug}")


def in_row(viewer: FrameLocator, label: str) -> Locator:
    """The row of the panel widget labelled ``label``."""
    return viewer.get_by_text(label, exact=True).locator(
        "xpath=ancestor::*[contains(@class, 'Flex-root')][1]")


def answer_question(viewer: FrameLocator, lesson: Lesson, k: int, wrong_first: bool) -> None:
    """Answer step ``k``'s question as a student would (``wrong_first``: one wrong try
    before), and see the page check it."""
    question = lesson.steps[k].question
    assert question is not None
    expect(viewer.get_by_text(question.prompt)).to_be_visible()
    if question.kind == "bits":
        bits = in_row(viewer, BITS_LABEL)
        picks = sorted(question.bits)
        for bit in picks[:1] if wrong_first else picks:
            bits.get_by_role("button", name=str(bit), exact=True).click()
        viewer.get_by_role("button", name=CHECK).click()
        if wrong_first:
            expect(viewer.get_by_text("Not quite:", exact=True)).to_be_visible()
            for bit in picks[1:]:
                bits.get_by_role("button", name=str(bit), exact=True).click()
            viewer.get_by_role("button", name=CHECK).click()
    elif question.kind == "action":
        actions = in_row(viewer, "Greedy action")
        if wrong_first:
            wrong = next(a for a in ("forward", "left", "right") if a != question.answer)
            actions.get_by_role("button", name=wrong, exact=True).click()
            expect(viewer.get_by_text("Not quite:", exact=True)).to_be_visible()
        actions.get_by_role("button", name=str(question.answer), exact=True).click()
    else:
        right = question.choices.index(str(question.answer))
        if wrong_first:
            other = 1 if right == 0 else 0
            viewer.get_by_role("button", name=choice_label(other, question.choices[other])).click()
            expect(viewer.get_by_text("Not quite:", exact=True)).to_be_visible()
        viewer.get_by_role("button", name=choice_label(right, str(question.answer))).click()
    expect(viewer.get_by_text("Right.", exact=True)).to_be_visible()
    expect(viewer.get_by_text(question.explain)).to_be_visible()


def check_step(module_live: LiveApp, viewer: FrameLocator, session: Session, lesson: Lesson,
               k: int) -> None:
    step = lesson.steps[k]
    expect(viewer.get_by_text(f"step {k + 1} of {len(lesson.steps)}")).to_be_visible(
        timeout=30_000)
    expect(viewer.get_by_text(step.title + ".").first).to_be_visible()
    expect(viewer.get_by_text(step.ask).first).to_be_visible()
    if step.scene.world is not None:
        wait_for(lambda: state(module_live, session)["world"] == step.scene.world,
                 what=f"world {step.scene.world}")
    if step.question is None:
        expect(viewer.get_by_text("Question:", exact=True)).to_have_count(0)
    if step.scene.tau_prime is not None:  # the what-if switch says what tau' the scene uses
        wait_for(lambda: state(module_live, session)["tau_prime"] == step.scene.tau_prime,
                 what=f"tau' {step.scene.tau_prime}")
        box = expect(in_row(viewer, TAU_BY_WALL).locator("input"))
        box.to_be_checked() if step.scene.tau_prime == "wall" else box.not_to_be_checked()
    if step.expect.empty:
        return
    view = module_live.context.hub.view(session.id)
    panel = module_live.context.hub.panel(session.id)
    assert view is not None and panel is not None
    expect_ = step.expect
    wait_for(lambda: set(expect_.lit) <= view.regions.lit and not set(expect_.dark) &
             view.regions.lit, what=f"{lesson.title} step {k + 1}: lit {expect_.lit}")
    for bit in expect_.bits_on:
        expect(viewer.locator(f'[data-bit="{bit}"][data-on="1"]')).to_be_visible()
    for bit in expect_.bits_off:
        expect(viewer.locator(f'[data-bit="{bit}"][data-on="0"]')).to_be_visible()
    if expect_.outlined:
        wait_for(lambda: set(panel.explore.highlight.regions) == set(expect_.outlined),
                 what=f"outlined {expect_.outlined}")


def lessons(module_live: LiveApp) -> list[tuple[str, str]]:
    listed = httpx.get(f"{module_live.url}api/teaching", timeout=10).json()["lessons"]
    return [(lesson["name"], lesson["label"]) for lesson in listed]


@pytest.mark.slow(seconds=30)
def test_every_step_of_every_lesson_shows_what_it_promises(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, viewer, session = module_tab
    panel = teaching(module_live, session)
    answered = 0
    for name, label in lessons(module_live):
        lesson = panel.lessons[name]
        pick(page, "lessons", label)
        for k in range(len(lesson.steps)):
            check_step(module_live, viewer, session, lesson, k)
            if lesson.steps[k].question is not None:  # wrong, then right: the first one
                answer_question(viewer, lesson, k, wrong_first=not answered)
                answered += 1
            page.wait_for_timeout(700)
            screenshot(page, f"lesson-{name}-step-{k + 1}")
            button = "Finish lesson" if k == len(lesson.steps) - 1 else "Next step"
            viewer.get_by_role("button", name=button).click()
        expect(viewer.get_by_text(f"{lesson.title}: done.")).to_be_visible()
        assert panel.running is None
    assert answered >= len(panel.lessons)  # one question at least per lesson, each answered


def test_previous_step_goes_back_and_sets_that_step_up_again(
    module_live: LiveApp, module_tab: tuple[Page, FrameLocator, Session]
) -> None:
    page, viewer, session = module_tab
    name, label = lessons(module_live)[0]
    lesson = teaching(module_live, session).lessons[name]
    pick(page, "lessons", label)
    check_step(module_live, viewer, session, lesson, 0)
    viewer.get_by_role("button", name="Next step").click()
    check_step(module_live, viewer, session, lesson, 1)
    viewer.get_by_role("button", name="Previous step").click()
    check_step(module_live, viewer, session, lesson, 0)
    assert teaching(module_live, session).running == (name, 0)


def test_a_demo_by_url_starts_once_the_viewer_is_there(
    module_live: LiveApp, module_browser: BrowserContext
) -> None:
    known = {s["id"] for s in sessions(module_live)}
    page, _ = open_viewer(module_browser, module_live, "?demo=eq5")
    session = newest_session(module_live, known)
    wait_for(lambda: (s := state(module_live, session))["world"] == "loop" and s["playing"],
             timeout=30, what="the eq5 demo from the URL")
    assert "office-eq5-split" in state(module_live, session)["policy"]
    page.close()
