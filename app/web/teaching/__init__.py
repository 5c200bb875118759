"""Teaching: one-click demos, guided lessons (TOML files in ``lessons/``), putting a demo's or
a step's setup on screen (:mod:`.stage`), the panel's Demos and Lessons folders, the companion
robot that drives a second policy beside the session's, and exploring by hand.

May import: ``app.web.panel``, ``app.web.scene``, ``app.web.session``, ``repro`` (the demo
policies), ``rlpr``, ``sim`` and viser.
"""
