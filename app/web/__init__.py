"""The web app: FastAPI on one public port (landing page, REST API, docs) with the viser
viewer behind a websocket proxy; one session per tab or one shared presenter session.

Public face: :func:`create_app`, :class:`WebSettings`; the rest are parts it assembles.
"""

from app.web.main import create_app
from app.web.settings import WebSettings

__all__ = ["WebSettings", "create_app"]
