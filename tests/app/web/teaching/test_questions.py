"""Questions in lessons: a step asks, the page checks the answer and explains, and
``rlpr-lab lesson check`` computes the bits and the greedy action a question calls right (a
teacher's wrong answer key would otherwise mark a right student wrong in front of the class).
The browser test (tests/browser/test_teaching.py) answers every shipped question in Chromium."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import viser

from app.web.teaching.lessons import LESSONS_DIR, LessonError, Question, parse_lesson
from app.web.teaching.question import QuestionView, verdict
from tests.app.web.teaching.test_lessons import _PROMISING, shipped


def lesson_text(question: str, policy: str = "new", noise: str = "{}") -> str:
    """test_lessons' one-step lesson in office at (3, 5) heading east, asking ``question``."""
    return (_PROMISING.replace('policy = "new"', f'policy = "{policy}"')
            .replace("noise = {}", f"noise = {noise}")
            .replace("[steps.expect]\n%s", f'[steps.question]\nprompt = "p"\nexplain = "e"\n'
                     f"{question}"))


def test_every_shipped_lesson_asks_at_least_one_question() -> None:
    kinds = set()
    for name, lesson in shipped().items():
        asked = [step.question for step in lesson.steps if step.question is not None]
        assert asked, f"{name} asks nothing the page can check"
        kinds |= {question.kind for question in asked}
    assert kinds == {"bits", "action", "choice"}


@pytest.mark.parametrize(("question", "message"), [
    ('kind = "bits"\nanswer = "forward"', "answer: expected the bits that are on"),
    ('kind = "bits"\nanswer = [1, 1]', "answer: expected the bits that are on, each once"),
    ('kind = "bits"\nanswer = [13]', "answer: expected bits 0..12, found [13]"),
    ('kind = "action"\nanswer = "jump"', "answer: expected an action (forward, left, right"),
    ('kind = "choice"\nchoices = ["a"]\nanswer = "a"', "choices: expected 2 to 5 different"),
    ('kind = "choice"\nchoices = ["a", "b"]\nanswer = "c"', "answer: expected one of the "
     "choices ('a', 'b'), found 'c'"),
    ('kind = "action"\nchoices = ["a", "b"]\nanswer = "left"', "choices: only for kind = "
     "'choice'"),
    ('kind = "guess"\nanswer = "a"', "steps[0].question.kind"),
])
def test_a_broken_question_says_which_field_is_wrong(question: str, message: str) -> None:
    with pytest.raises(LessonError) as error:
        parse_lesson(lesson_text(question).encode(), "mine.toml")
    assert any(line.startswith("mine.toml: steps[0].question") and message in line
               for line in error.value.problems), error.value.problems


def test_a_question_about_the_pose_must_not_play() -> None:
    text = lesson_text('kind = "bits"\nanswer = [0]').replace("[steps.question]",
                                                                "play = true\n[steps.question]")
    with pytest.raises(LessonError, match="the step must not play"):
        parse_lesson(text.encode(), "mine.toml")


BITS = Question(kind="bits", prompt="p", answer=(0, 1, 4, 5), explain="Because walls.")


def test_a_right_answer_is_explained() -> None:
    reply = verdict(BITS, frozenset({5, 4, 1, 0}), 0, "eq1")
    assert reply.right and reply.text == "**Right.** Because walls."
    choice = Question(kind="choice", prompt="p", choices=("a", "b"), answer="b", explain="E.")
    assert verdict(choice, "b", 3, "eq1").right


def test_a_wrong_answer_says_what_is_wrong_and_then_gives_the_answer() -> None:
    first = verdict(BITS, frozenset({0, 1, 2}), 0, "eq1")
    assert not first.right
    # the bits picked wrongly are named; the missing ones are counted, not given away
    assert first.text == ("**Not quite:** 2 bits you left out are on as well; 2 tau'(R3) is "
                          "off. Look again and try once more.")
    second = verdict(BITS, frozenset({0, 1, 2}), 1, "eq1")
    assert not second.right
    assert "The answer: bits 0 tau'(R1), 1 tau'(R2), 4 tau'(R5), 5 tau'(R6). Because walls." \
        in second.text
    action = Question(kind="action", prompt="p", answer="left", explain="E.")
    assert verdict(action, "forward", 0, "eq1").text.startswith("**Not quite:** not 'forward'")
    assert "The answer: 'left'. E." in verdict(action, "forward", 1, "eq1").text


@pytest.fixture(scope="module")
def gui() -> Iterator[viser.GuiApi]:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield server.gui
    finally:
        server.stop()


def test_the_panel_shows_the_reply_and_removes_the_question(gui: viser.GuiApi) -> None:
    view = QuestionView(gui, BITS, "eq1", 3, order=10.0)
    assert view.prompt.content == "**Question:** p"
    assert view.picked.content.startswith("Your pick: no bit yet")
    for bit in (0, 1, 4, 5, 6, 6):  # a second click drops a bit
        view._toggle(bit)
    assert view.picked.content == ("Your pick: 0 tau'(R1), 1 tau'(R2), 4 tau'(R5), "
                                   "5 tau'(R6)")
    view.answer(frozenset({0}))
    assert view.feedback.content.startswith("**Not quite:**") and view.wrong == 1
    view.answer(frozenset({0, 1, 4, 5}))
    assert view.feedback.content == "**Right.** Because walls." and view.right
    orders = [h.order for h in view._handles]
    assert orders == sorted(orders) and orders[0] == 10.0  # prompt, bits, pick, check, reply
    view.remove()
    assert all(h._impl.removed for h in view._handles)


def check(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str) -> list[str]:
    from app.cli import main

    path = tmp_path / "mine.toml"
    path.write_text(text)
    main(["lesson", "check", str(path), "--data-dir", str(tmp_path)])
    return [line.removeprefix(f"{path}: ") for line in capsys.readouterr().out.splitlines()]


AT = "at (3, 5, 0 deg) psi_r has bits [0, 1, 4, 5], lights ['R1', 'R2', 'R3', 'R5', 'R6', 'R7']"


def test_lesson_check_computes_the_bits_a_question_calls_right(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ok = check(tmp_path, capsys, lesson_text('kind = "bits"\nanswer = [5, 4, 1, 0]'))
    assert ok[0].endswith("ok, 'x', 1 steps, 0 of them promising what is on screen, each "
                          "computed; 1 question, 1 answer computed")
    assert check(tmp_path, capsys, lesson_text('kind = "bits"\nanswer = [0, 1, 4]')) == [
        f"steps[0].question.answer: bits [0, 1, 4] are not the bits on: {AT}"]
    noisy = check(tmp_path, capsys, lesson_text('kind = "bits"\nanswer = [0, 1, 4, 5]',
                                                noise="{ rho = 10 }"))
    assert noisy[0].startswith("steps[0].question: answered under line noise rho = 10")


def test_lesson_check_computes_the_greedy_action_a_question_calls_right(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """At (3, 5) heading east in office, the shipped demo policy office-grlpr's greedy
    action (lessons/4-grlpr.toml says so, and lesson check computed it)."""
    shipped_answer = parse_lesson((LESSONS_DIR / "4-grlpr.toml").read_bytes(), "4").steps[0]
    assert shipped_answer.question is not None and shipped_answer.scene.pose == (3.0, 5.0, 0.0)
    greedy = str(shipped_answer.question.answer)
    wrong = next(a for a in ("forward", "left", "right") if a != greedy)
    grlpr = dict(policy="office-grlpr")
    assert check(tmp_path, capsys, lesson_text(f'kind = "action"\nanswer = "{greedy}"',
                                               **grlpr))[0].endswith("1 answer computed")
    out = check(tmp_path, capsys, lesson_text(f'kind = "action"\nanswer = "{wrong}"', **grlpr))
    assert len(out) == 1 and out[0].startswith(
        f"steps[0].question.answer: {wrong!r} is not the greedy action, {greedy!r} is (Q: "
        "forward ")
    assert check(tmp_path, capsys, lesson_text('kind = "action"\nanswer = "left"')) == [
        "steps[0].question: an 'action' question needs a demo policy (scene.policy in this or "
        "an earlier step): a new learner's Q values are all 0, every action ties"]
    unreliable = check(tmp_path, capsys, lesson_text(
        f'kind = "action"\nanswer = "{greedy}"', noise="{ sigma = 0.5 }", **grlpr))
    assert unreliable == ["steps[0].question: answered under sigma = 0.5, whose landmark scans "
                          "are random: expected sigma = 1 in a step with an 'action' question"]
