"""HTML for the side panel: legend, psi_r bits, Q-value bars, learning numbers.

Pure functions of plain values (strings out), so they are easy to test; viser shows them with
``gui.add_html``. Colours are the scene's (``app.web.scene.world_scene``,
``app.web.scene.overlays``).
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Sequence

import numpy as np

from app.web.scene.overlays import (
    ACTION_COLOURS,
    DROPPED_COLOUR,
    EDGE_ON,
    NEAR_ON,
    NOTHING_COLOUR,
    PIECE_COLOUR,
    RING_ON,
    UNKNOWN_COLOUR,
)
from app.web.scene.world_scene import GOAL_COLOUR, START_COLOUR, landmark_colour
from rlpr.observation import describe_bits
from rlpr.regions import Variant, num_tau_prime_bits
from sim.config import ACTION_NAMES

_FONT = "font: 12px system-ui, sans-serif"
_TEXT_STYLE = "font-size:0.875em;line-height:1.45;padding:0 0.857em 0.714em"


def text_html(inner: str) -> str:
    """The panel's running text as HTML (``inner`` is HTML already), laid out as viser 1.1.1
    lays out its markdown (its text size and line height, its padding: measured in the page),
    so the two look the same."""
    return f'<div style="{_TEXT_STYLE}">{inner}</div>'


def _rgb(colour: Sequence[int]) -> str:
    r, g, b = (int(v) for v in colour[:3])
    return f"rgb({r},{g},{b})"


def _swatch(colour: Sequence[int], label: str, *, dashed: bool = False, line: bool = False) -> str:
    if line:
        style = "dashed" if dashed else "solid"
        mark = (f'<span style="display:inline-block;width:18px;height:0;border-top:3px {style} '
                f'{_rgb(colour)};vertical-align:middle;margin-right:4px"></span>')
    else:
        mark = (f'<span style="display:inline-block;width:11px;height:11px;background:'
                f'{_rgb(colour)};border-radius:2px;vertical-align:middle;margin-right:4px">'
                f"</span>")
    return f'<span style="white-space:nowrap;margin-right:8px">{mark}{html.escape(label)}</span>'


def legend_html(landmarks: Iterable[int], num_actions: int) -> str:
    """Walls by landmark id, the scans, the pieces, regions and the Q-map colours."""
    ids = sorted({int(m) for m in landmarks})
    walls = " ".join(_swatch(landmark_colour(m), str(m) if m >= 0 else "none") for m in ids)
    scans = " ".join([
        _swatch((120, 120, 120), "hit: colour of the landmark it reports", line=True),
        _swatch(NOTHING_COLOUR, "nothing in range", line=True),
        _swatch(DROPPED_COLOUR, "lost to sigma", line=True, dashed=True),
    ])
    regions = " ".join([
        _swatch(NEAR_ON[0], "tau: near region R9..R13 on"),
        _swatch(RING_ON[0], "tau': both regions of the pair"),
        _swatch(EDGE_ON, "tau': the boundary a piece crosses", line=True),
    ])
    actions = " ".join(_swatch(ACTION_COLOURS[a], ACTION_NAMES[a]) for a in range(num_actions))
    return (
        f'<div style="{_FONT};line-height:1.7">'
        f"<b>Walls</b> (landmark id): {walls}<br>"
        f"{_swatch(PIECE_COLOUR, 'detected pieces (noisy line detection)', line=True)}"
        f"{_swatch(GOAL_COLOUR, 'goal')}"
        f"{_swatch(START_COLOUR, 'start areas', line=True)}<br>"
        f"<b>Landmark scans</b>: {scans}<br>"
        f"<b>RLPR</b>: {regions} (ring regions drawn cut at 1.6 m)<br>"
        f"<b>Q map</b>: {actions} {_swatch(UNKNOWN_COLOUR, 'no value yet')}</div>"
    )


def bits_html(variant: Variant, rlpr: int, landmarks: Sequence[int] = ()) -> str:
    """psi = (c1..c7, psi_r): the scans' ids, then every bit of psi_r with its label."""
    tau_prime = num_tau_prime_bits(variant)
    chips = []
    for k, (label, on) in enumerate(describe_bits(variant, rlpr)):
        colour = (EDGE_ON if k < tau_prime else NEAR_ON[0]) if on else (235, 235, 235)
        ink = "white" if on else "#555"
        chips.append(
            f'<span data-bit="{k}" data-on="{int(on)}" style="display:inline-block;'
            f"padding:1px 5px;margin:2px;border-radius:8px;background:{_rgb(colour)};"
            f'color:{ink}">{k}: {html.escape(label)}</span>')
    scans = ", ".join("-" if c < 0 else str(int(c)) for c in landmarks)
    head = f"c = ({scans}) · " if landmarks else ""
    return (f'<div style="{_FONT}"><b>psi</b>: {head}psi_r = {rlpr} '
            f'(0b{rlpr:0{tau_prime + 5}b})<br>{"".join(chips)}</div>')


def q_bars_html(fine: np.ndarray, coarse: np.ndarray, *, grlpr: bool, action: int | None,
                explored: bool = False) -> str:
    """One bar per action (Q = fine + coarse), greedy highlighted; for GRLPR the two parts
    as thin bars under each. An SVG, symmetric around Q = 0."""
    q = fine + coarse if grlpr else fine
    greedy = int(np.argmax(q))
    scale = max(float(np.abs(np.concatenate([q, fine, coarse])).max(initial=0.0)), 1e-6)
    row_h = 30 if grlpr else 20
    width, left, mid_w = 232, 58, 112
    zero = left + mid_w / 2
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" '
             f'height="{row_h * len(q) + 6}" style="{_FONT}">']
    for a, value in enumerate(q):
        y = 3 + a * row_h
        w = float(value) / scale * mid_w / 2
        colour = _rgb(ACTION_COLOURS[a % len(ACTION_COLOURS)])
        stroke = ' stroke="black" stroke-width="2"' if a == greedy else ""
        name = html.escape(ACTION_NAMES[a])
        mark = " *" if a == greedy else ""
        taken = " ◀" if a == action else ""
        parts.append(
            f'<text x="0" y="{y + 12}" font-weight="{"bold" if a == greedy else "normal"}">'
            f"{name}{mark}</text>"
            f'<rect data-action="{a}" data-greedy="{int(a == greedy)}" '
            f'x="{min(zero, zero + w):.1f}" y="{y}" width="{abs(w):.1f}" height="14" '
            f'fill="{colour}"{stroke}/>'
            f'<text x="{left + mid_w + 4}" y="{y + 12}">{value:+.3f}{taken}</text>')
        if grlpr:
            for offset, part, shade in ((15, fine[a], "#888"), (19, coarse[a], "#444")):
                pw = float(part) / scale * mid_w / 2
                parts.append(f'<rect x="{min(zero, zero + pw):.1f}" y="{y + offset}" '
                             f'width="{abs(pw):.1f}" height="3" fill="{shade}"/>')
    parts.append(f'<line x1="{zero}" y1="0" x2="{zero}" y2="{row_h * len(q) + 6}" '
                 'stroke="#999"/></svg>')
    note = ("<br>thin bars: fine tiling (grey), coarse psi_r tile (dark)" if grlpr else "")
    chose = ("" if action is None else
             f"<br>last action: {html.escape(ACTION_NAMES[action])}"
             f"{' (exploring)' if explored else ''} · * greedy")
    return f'<div style="{_FONT}">{"".join(parts)}{chose}{note}</div>'


def learning_html(td_error: float, traces: int, learning: bool, observations: int) -> str:
    mode = "learn mode (epsilon-greedy, Q(lambda))" if learning else "test mode (greedy)"
    return text_html(f"{mode} · TD error <b>{td_error:+.4f}</b> · live traces <b>{traces}</b>"
                     f" · table rows <b>{observations}</b>")
