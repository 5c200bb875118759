"""The side panel of one session: its controls (play, step, speed, the reading and the noise
sliders), the bigger buttons (background training, save, load, transfer), the HTML of its
readouts (psi chips, Q bars, learning numbers) and :class:`~app.web.panel.view.SessionView`,
which paints one session onto one scene and one panel.

May import: ``app.web.session``, ``app.web.scene``, ``rlpr``, ``sim`` and viser.
"""
