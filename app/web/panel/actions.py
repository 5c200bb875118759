"""The rest of the side panel: teaching views, background training, saving and loading
policies, transfer to another world. The work is done by
:class:`~app.web.panel.controller.SessionController`; this module only wires widgets to it.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import viser

from app.errors import first_line
from app.web.panel.controller import TRANSFER_METHODS, SessionController
from app.web.panel.controls import by_person, set_value, world_options
from app.web.panel.view import InfoPanel, ViewOptions
from app.web.session.inbox import Command, SetView
from app.web.session.setup import Views

log = logging.getLogger(__name__)
Send = Callable[[Command], Any]


def default_policy_name(world: str, episodes: int) -> str:
    """A name that passes the storage's pattern (lower case, digits, - and _)."""
    base = re.sub(r"[^a-z0-9_-]+", "-", world.lower()).strip("-") or "policy"
    return f"{base}-{episodes}"[:64]


class ActionPanel:
    """Teaching-view toggles, Train / Save / Load, Transfer."""

    def __init__(self, gui: viser.GuiApi, send: Send, controller: SessionController,
                 options: ViewOptions, info: InfoPanel, world: str) -> None:
        self._send = send
        self._controller = controller
        self._options = options
        self._info = info
        self._folders = [self._views(gui), self._training(gui, world), self._transfer(gui, world)]

    # --- teaching views ----------------------------------------------------------------
    def _views(self, gui: viser.GuiApi) -> viser.GuiFolderHandle:
        folder = gui.add_folder("Teaching views", order=3)
        with folder:
            self.regions = gui.add_checkbox("RLPR regions", self._options.regions)
            self.labels = gui.add_checkbox("Region labels", self._options.region_labels)
            self.q_map = gui.add_checkbox(
                "Q map", False, hint="Greedy action or max Q at every place of the world, for "
                "the heading below (a probe robot is put at each grid cell)")
            self.q_quantity = gui.add_dropdown("Q map shows", ("greedy action", "max Q"),
                                               initial_value=self._options.q_map_quantity)
            self.q_heading = gui.add_slider("Q map heading (deg)", min=-180, max=180, step=15,
                                            initial_value=90)
            self.traces = gui.add_checkbox(
                "Eligibility traces", False, hint="Heat along the trail: the steps whose "
                "(observation, action) still carry a trace")
        self.regions.on_update(by_person(self._on_client_view))
        self.labels.on_update(by_person(self._on_client_view))
        self.q_quantity.on_update(by_person(self._on_client_view))
        for handle in (self.q_map, self.q_heading, self.traces):
            handle.on_update(by_person(self._on_session_view))
        return folder

    def _on_client_view(self) -> None:
        self._options.regions = bool(self.regions.value)
        self._options.region_labels = bool(self.labels.value)
        self._options.q_map_quantity = (
            "max Q" if self.q_quantity.value == "max Q" else "greedy action")

    def views(self) -> Views:
        """The teaching views as the boxes show them now."""
        return Views(regions=bool(self.regions.value), labels=bool(self.labels.value),
                     q_map=bool(self.q_map.value), q_map_heading=float(self.q_heading.value),
                     traces=bool(self.traces.value))

    def reflect_views(self, views: Views) -> None:
        """A demo or lesson chose the views (app.web.teaching.stage): the boxes follow, and so do
        the scene's options and the session's view."""
        set_value(self.regions, views.regions)
        set_value(self.labels, views.labels)
        set_value(self.q_map, views.q_map)
        set_value(self.q_heading, round(views.q_map_heading))
        set_value(self.traces, views.traces)
        self._on_client_view()
        self._on_session_view()

    def _on_session_view(self) -> None:
        self._send(SetView(q_map=bool(self.q_map.value),
                           q_map_heading=math.radians(float(self.q_heading.value)),
                           traces=bool(self.traces.value)))

    # --- training and policies ---------------------------------------------------------
    def _training(self, gui: viser.GuiApi, world: str) -> viser.GuiFolderHandle:
        folder = gui.add_folder("Train and policies", order=4)
        with folder:
            self.episodes = gui.add_number("Episodes", 200, min=1, max=100_000, step=100)
            self.train = gui.add_button("Train in background", icon=viser.Icon.SCHOOL)
            self.policy_name = gui.add_text("Policy name", default_policy_name(world, 200))
            self.save = gui.add_button("Save policy", icon=viser.Icon.DEVICE_FLOPPY)
            names = self._controller.policy_names()
            self.saved = gui.add_dropdown("Saved policies", names or ("(none)",))
            self.load = gui.add_button("Load policy", icon=viser.Icon.FOLDER_OPEN)
            # the name, never the server's folders: every viewer reads this (as /api/health)
            self.policy_message = gui.add_markdown(
                "Policies live in the server's data folder, `policies/`.")
        self.train.on_click(lambda _: self._on_train())
        self.save.on_click(lambda _: self._on_save())
        self.load.on_click(lambda _: self._on_load())
        return folder

    def _on_train(self) -> None:
        episodes = int(self.episodes.value)
        try:
            self._controller.train(episodes)
        except Exception as error:  # shown to the person, never a traceback
            self._info.training_progress(1.0, f"**Not started:** {first_line(error)}")

    def _on_save(self) -> None:
        try:
            path = Path(self._controller.save(str(self.policy_name.value).strip()))
        except Exception as error:
            self.policy_message.content = f"**Not saved:** {first_line(error)}"
            return
        self.policy_message.content = f"Saved policy `{path.stem}` (`policies/{path.name}`)."
        self._refresh_saved()

    def _refresh_saved(self) -> None:
        names = self._controller.policy_names()
        self.saved.options = names or ("(none)",)

    def _on_load(self) -> None:
        name = str(self.saved.value)
        try:
            label = self._controller.load(name)
        except Exception as error:
            self.policy_message.content = f"**Not loaded:** {first_line(error)}"
            return
        self.policy_message.content = f"Driving with {label}."

    # --- transfer ----------------------------------------------------------------------
    def _transfer(self, gui: viser.GuiApi, world: str) -> viser.GuiFolderHandle:
        folder = gui.add_folder("Transfer", order=5)
        names = self._controller.world_names()
        others = [n for n in names if n != world] or names
        with folder:
            self.target = gui.add_dropdown("Target world", names, initial_value=others[0])
            self.method = gui.add_dropdown("Method", tuple(TRANSFER_METHODS),
                                           initial_value=tuple(TRANSFER_METHODS)[2])
            self.run_transfer = gui.add_button("Transfer and drive", icon=viser.Icon.ARROW_RIGHT)
        self.run_transfer.on_click(lambda _: self._on_transfer())
        return folder

    def offer_worlds(self, names: list[str]) -> None:
        """The worlds there are now as transfer targets (keeps the selection)."""
        self.target.options = world_options(names, self.target.value, self.target.options)

    def _on_transfer(self) -> None:
        method = TRANSFER_METHODS[self.method.value]
        try:
            result = self._controller.transfer(str(self.target.value), method)
        except Exception as error:
            self._info.show_transfer(f"**Transfer not done:** {first_line(error)}")
            return
        self._info.show_transfer(result)

    def remove(self) -> None:
        for folder in self._folders:
            folder.remove()
