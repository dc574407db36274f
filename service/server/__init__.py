"""The planning server: one asyncio ZMQ ROUTER socket in front of a pool of worker processes.

The server process holds the socket, the scenes and the episode state (seed, last known robot
state) and never imports the planning stack; worker processes (:mod:`.worker_main`) load the
robot once and plan. :class:`ServerConfig` is what the user chose, :class:`Server` is what runs.
"""

from .config import ConfigError, ServerConfig
from .server import Server

__all__ = ["ConfigError", "Server", "ServerConfig"]
