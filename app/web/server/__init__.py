"""Serving the web app: :func:`~app.web.server.main.create_app` assembles FastAPI, the REST
API and the viser viewer on one public port; the hub decides which session a tab sees; the
worker processes of ``--workers N``; who may open the viewer; the viser fixes and guards;
memory given back when tabs leave; the app in a background thread for tests and benchmarks.

May import every other room of ``app.web``, ``app.api`` and the layers below.
"""
