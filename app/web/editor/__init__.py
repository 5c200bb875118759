"""Editor mode: a world built in the browser by clicks and drags, its problems shown live,
undo and redo, saved atomically to the data folder.

:mod:`.draft` is one snapshot of the edited world, :mod:`.state` the edited world with its
history and operations (no viser), :mod:`.problems` maps its problems to what they are about,
:mod:`.drawing` draws it with pointer callbacks, :mod:`.mode` wires it to a tab: its panel is
:mod:`.gui`, its clicks and drags :mod:`.pointer`.

May import: ``app.web.scene``, ``app.web.session``, ``sim`` and viser.
"""
