"""The REST API for worlds, policies and training runs in the data folder (docs/api.md).

Public face: :data:`routers` (include them all), :func:`add_error_handlers`,
:class:`BodyLimit` (the request size cap) and :class:`ApiState` (kept on ``app.state.api``).
"""

from app.api import policies, runs, worlds
from app.api.deps import ApiState, is_loopback
from app.api.errors import add_error_handlers
from app.api.limits import BodyLimit

routers = (worlds.router, policies.router, runs.router)

__all__ = ["ApiState", "BodyLimit", "add_error_handlers", "is_loopback", "routers"]
