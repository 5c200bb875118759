"""What is drawn in a tab's 3D scene: the world (grid, walls, goal, start regions, the robot
and its trail), the overlays of what the robot perceives (rays, detected pieces, RLPR regions
lit per bit, the Q map), the "Explain bit" highlight, label placement, the camera fit and the
per-view frame cost.

May import: ``app.web.session`` (the world view, the Q map), ``rlpr``, ``sim`` and viser.
"""
