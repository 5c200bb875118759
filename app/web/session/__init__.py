"""A session and what it runs: one world, one robot, its learner, owned by one thread.

Holds :class:`~app.web.session.session.Session` (its command handling in
:mod:`~app.web.session.session_commands`, the state and frames it publishes in
:mod:`~app.web.session.session_state`) and its command inbox, the live learners
(:mod:`~app.web.session.live_agent`, :mod:`~app.web.session.exploring_agent`), the frame
clock every session paints through, the live curve, the Q map, the scene setups of demos and
lessons, and the bounded pool of background jobs.

May import: ``sim``, ``rlpr``, ``repro`` and the Python/numpy stack; nothing else of ``app``
(it is the bottom room of the web app: scene, panel, editor, teaching and server sit above).
"""
