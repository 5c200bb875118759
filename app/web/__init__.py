"""The web app: FastAPI on one public port (landing page, REST API, docs) with the viser
viewer behind a websocket proxy; one session per tab or one shared presenter session.

Rooms, from the bottom up (each may import the ones before it):

- :mod:`.session`: a session, its command inbox, its live learner, the frame clock, jobs;
- :mod:`.scene`: what the 3D scene draws;
- :mod:`.panel`: the side panel and the view that paints a session;
- :mod:`.editor` and :mod:`.teaching`: editor mode; demos, lessons, exploring by hand;
- :mod:`.server`: assembling the app, tabs and workers, access, viser fixes.

Public face: :func:`create_app`, :class:`WebSettings`; the rest are parts it assembles.
"""

from app.web.server.main import create_app
from app.web.server.settings import WebSettings

__all__ = ["WebSettings", "create_app"]
