"""The static page: a meshcat window without a server, and the check that it loads nothing.

:class:`StaticWindow` keeps a meshcat scene in this process (no server, no socket):
each command goes through meshcat's own server code, so
:meth:`meshcat.Visualizer.static_html` gives the page meshcat's server would give,
with every object id renumbered in drawing order (the same scene, the same bytes).
:func:`external_urls` lists what a page would load from elsewhere.
"""

from __future__ import annotations

import re
import types
import uuid
import warnings

import umsgpack

with warnings.catch_warnings():  # meshcat's server imports zmq.eventloop.ioloop, deprecated
    warnings.simplefilter("ignore", DeprecationWarning)
    from meshcat.servers.tree import SceneTree
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

_URL_PATTERN = re.compile(
    r"""(?:\bsrc\s*=\s*["']?|\bhref\s*=\s*["']?|url\(\s*["']?|@import\s+["']?)\s*((?:https?:)?//[^"'\s)>]*)""",
    re.IGNORECASE,
)
_UUID = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")


class _Reply:
    """The stand-in bridge's socket: keeps the replies meshcat's server code sends."""

    def __init__(self) -> None:
        self.messages: list[bytes] = []

    def send(self, message: bytes) -> None:
        self.messages.append(message)


class StaticWindow:
    """A meshcat window that keeps the scene in this process: no server, no socket.

    Each command is handed to meshcat's own server code
    (:meth:`ZMQWebSocketBridge.handle_zmq`, on a stand-in bridge with just a scene
    tree), so :meth:`meshcat.Visualizer.static_html` gives the page meshcat's server
    would give. Object ids are renumbered in drawing order, for reproducible pages.
    """

    def __init__(self) -> None:
        self._bridge = types.SimpleNamespace(
            tree=SceneTree(),
            zmq_socket=_Reply(),
            websocket_pool=set(),
            forward_to_websockets=lambda frames: None,
        )
        self._ids: dict[str, str] = {}

    def _stable(self, value):
        if isinstance(value, dict):
            return {key: self._stable(item) for key, item in value.items()}
        if isinstance(value, list):
            return [self._stable(item) for item in value]
        if isinstance(value, str) and _UUID.match(value):
            if value not in self._ids:
                self._ids[value] = str(uuid.UUID(int=len(self._ids) + 1))
            return self._ids[value]
        return value

    def _handle(self, frames: list[bytes]) -> bytes:
        ZMQWebSocketBridge.handle_zmq(self._bridge, frames)
        return self._bridge.zmq_socket.messages.pop()

    def send(self, command) -> None:
        """Apply one meshcat command (its object ids renumbered) to the scene tree.

        Raises:
            RuntimeError: meshcat's server code refused the command.
        """
        data = self._stable(command.lower())
        frames = [data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)]
        reply = self._handle(frames)
        if reply != b"ok":
            raise RuntimeError(f"meshcat refused a {data['type']} command: {reply!r}")

    def get_scene(self) -> str:
        """The scene's HTML page, as meshcat's server would serve it."""
        return self._handle([b"get_scene"]).decode("utf-8")


def external_urls(page: str) -> list[str]:
    """The absolute URLs a page would load: ``src=``, ``href=``, ``url(...)``, ``@import``.

    Args:
        page: HTML text.

    Returns:
        The URLs found (``http://``, ``https://`` or scheme-relative ``//``), in order.

    Example:
        >>> external_urls('<img src="https://x.org/a.png"><a href=#top>top</a>')
        ['https://x.org/a.png']
    """
    return _URL_PATTERN.findall(page)
