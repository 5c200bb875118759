"""Editor mode: a world built in the browser by clicks and drags, its problems shown live,
undo and redo, saved atomically to the data folder.

:mod:`.state` holds the edited world (no viser), :mod:`.problems` maps its problems to what
they are about, :mod:`.drawing` draws it with pointer callbacks, :mod:`.mode` wires it to a tab.

May import: ``app.web.scene``, ``app.web.session``, ``sim`` and viser.
"""
