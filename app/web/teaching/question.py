"""A lesson step's question in the panel: the student answers, the page checks and explains.

Three kinds (``app.web.teaching.lessons.Question``): pick the bits of psi_r that are on (the
bit buttons toggle, "Check" checks), pick the greedy action, or pick one of a few choices
(a click checks). :func:`verdict` decides and words the reply; it is plain Python, so the
wording is tested without a browser.

A wrong answer says what is wrong without giving the answer away (the bits missing and the
ones that are off, by name); after :data:`TRIES_BEFORE_ANSWER` wrong tries the reply gives the
answer with its explanation, so nobody is stuck on a step.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import viser

from app.web.teaching.lessons import Question
from rlpr.regions import Variant, bit_labels, num_bits
from sim.config import ACTION_NAMES

TRIES_BEFORE_ANSWER = 2
CHECK = "Check my bits"
BITS_LABEL = "Bits on"
ACTION_LABEL = "Greedy action"


@dataclass(frozen=True)
class Verdict:
    right: bool
    text: str
    """Markdown for the panel."""


def choice_label(k: int, choice: str) -> str:
    """The button of choice ``k``: "A. about 4 %"."""
    return f"{'ABCDE'[k]}. {choice}"


def _bits(bits: frozenset[int] | set[int], variant: Variant) -> str:
    names = bit_labels(variant)
    return ", ".join(f"{b} {names[b]}" if b < len(names) else str(b) for b in sorted(bits))


def verdict(question: Question, given: str | frozenset[int], wrong_before: int,
            variant: Variant) -> Verdict:
    """Is ``given`` (a choice or an action; a set of bits) right, and what the page says.
    ``wrong_before``: wrong tries before this one."""
    if question.kind == "bits":
        picked = frozenset(given) if not isinstance(given, str) else frozenset()
        right = picked == question.bits
        missing, extra = question.bits - picked, picked - question.bits
        wrong = []
        if missing:
            wrong.append(f"{len(missing)} bit{'s' * (len(missing) > 1)} you left out "
                         f"{'are' if len(missing) > 1 else 'is'} on as well")
        if extra:
            wrong.append(f"{_bits(extra, variant)} {'are' if len(extra) > 1 else 'is'} off")
        miss = "; ".join(wrong)
        answer = f"bits {_bits(question.bits, variant)}" if question.bits else "no bit at all"
    else:
        right = given == question.answer
        miss = f"not {given!r}"
        answer = f"{question.answer!r}"
    if right:
        return Verdict(True, f"**Right.** {question.explain}")
    if wrong_before + 1 >= TRIES_BEFORE_ANSWER:
        return Verdict(False, f"**Not quite** ({miss}). The answer: {answer}. "
                              f"{question.explain}")
    return Verdict(False, f"**Not quite:** {miss}. Look again and try once more.")


class QuestionView:
    """The widgets of one question in the Lessons folder, at ``order`` (removed with
    :meth:`remove` when the step changes)."""

    def __init__(self, gui: viser.GuiApi, question: Question, variant: Variant,
                 num_actions: int, order: float, step: float = 0.01) -> None:
        self.question, self._variant = question, variant
        self._lock = threading.Lock()
        self._picked: set[int] = set()
        self.wrong = 0
        self.right = False
        self.prompt = gui.add_markdown(f"**Question:** {question.prompt}", order=order)
        self._handles: list[viser.GuiMarkdownHandle | viser.GuiButtonHandle |
                            viser.GuiButtonGroupHandle] = [self.prompt]
        if question.kind == "bits":
            bits = gui.add_button_group(BITS_LABEL, [str(k) for k in range(num_bits(variant))],
                                        order=order + step, hint="a click picks a bit, "
                                        "another click drops it")
            self.picked = gui.add_markdown(self._picked_text(), order=order + 2 * step)
            check = gui.add_button(CHECK, order=order + 3 * step)
            bits.on_click(lambda event: self._toggle(int(str(event.target.value))))
            check.on_click(lambda _: self._reply(frozenset(self._picked)))
            self._handles += [bits, self.picked, check]
        elif question.kind == "action":
            actions = gui.add_button_group(ACTION_LABEL, ACTION_NAMES[:num_actions],
                                           order=order + step)
            actions.on_click(lambda event: self._reply(str(event.target.value)))
            self._handles.append(actions)
        else:
            # one button per choice (a button group would squeeze sentences into one row),
            # lettered: "forward" alone would read like the Drive button of that name
            for k, choice in enumerate(question.choices):
                button = gui.add_button(choice_label(k, choice),
                                        order=order + step * (1 + 0.1 * k))
                button.on_click(self._choose(choice))
                self._handles.append(button)
        self.feedback = gui.add_markdown("", order=order + step * 5)
        self._handles.append(self.feedback)

    def _picked_text(self) -> str:
        if not self._picked:
            return "Your pick: no bit yet (click the bits that are on)."
        return f"Your pick: {_bits(self._picked, self._variant)}"

    def _toggle(self, bit: int) -> None:
        with self._lock:
            self._picked ^= {bit}
            self.picked.content = self._picked_text()

    def _choose(self, choice: str) -> Callable[[object], None]:
        return lambda _: self._reply(choice)

    def _reply(self, given: str | frozenset[int]) -> None:
        self.answer(given)

    def answer(self, given: str | frozenset[int]) -> Verdict:
        """Check ``given`` and show the reply (also for tests and the REST API)."""
        with self._lock:
            reply = verdict(self.question, given, self.wrong, self._variant)
            if reply.right:
                self.right = True
            else:
                self.wrong += 1
            self.feedback.content = reply.text
        return reply

    def remove(self) -> None:
        for handle in self._handles:
            handle.remove()
