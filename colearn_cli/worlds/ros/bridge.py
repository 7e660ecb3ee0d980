"""The rosbridge connection the ROS world talks through: roslibpy in the field, fakes in tests.

roslibpy is imported only when a real bridge is opened.
"""

from __future__ import annotations

import json
import threading
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any
from typing import Protocol as TypingProtocol

from colearn_cli.worlds.base import WorldError

#: how long close() waits for what it queued (a hold, the close frame) to be written and the
#: bridge to answer the close; a hung bridge takes this long to give up on
CLOSE_WAIT_S = 1.0


class Publish(TypingProtocol):
    def __call__(self, msg: dict, valid: Callable[[], bool] | None = None) -> None: ...


class Bridge(ABC):
    """The few rosbridge operations the world uses; roslibpy in the field, fakes in tests."""

    @property
    @abstractmethod
    def connected(self) -> bool: ...

    @abstractmethod
    def subscribe(self, topic: str, msg_type: str, callback: Callable[[dict], None]) -> None: ...

    @abstractmethod
    def publisher(self, topic: str, msg_type: str, queue_size: int = 10) -> Publish:
        """A function that publishes one message. Its `valid` argument, when given, is asked
        just before the message is written to the socket: False drops it (a stop came, or it
        is older than its time-to-live)."""

    @abstractmethod
    def on_close(self, callback: Callable[[], None]) -> None: ...

    def on_status(self, callback: Callable[[dict], None]) -> None:
        """rosbridge's status messages (v2 protocol: op "status", level, msg, optional id), at
        level error and above: how a bridge that implements them says it refused an advertise,
        publish or subscribe (rosbridge_suite sends none: it logs its refusals)."""
        return None

    def topics(self, timeout: float = 2.0) -> dict[str, str] | None:
        """Topic name -> type as rosapi lists them; None when rosapi does not answer."""
        return None

    def subscribers(self, topic: str, timeout: float = 2.0) -> list[str] | None:
        """The nodes subscribed to a topic as rosapi lists them; None when rosapi does not answer."""
        return None

    @abstractmethod
    def close(self) -> None: ...


class RoslibpyBridge(Bridge):
    """rosbridge v2 over a websocket through roslibpy (Twisted transport, its own thread)."""

    def __init__(self, host: str, port: int, timeout: float = 5.0) -> None:
        try:
            import roslibpy  # noqa: PLC0415 - heavy and optional: only the real world needs it
        except ImportError as exc:  # pragma: no cover - roslibpy is a dependency
            raise WorldError(f"roslibpy is not installed ({exc}); pip install roslibpy") from None
        self._roslibpy = roslibpy
        self.url = f"ws://{host}:{port}"
        self.ros = roslibpy.Ros(host=host, port=port)
        self._topics: list[Any] = []
        self._closed = False
        self.dropped = 0  # messages not written: stale, behind a stop, or behind a full socket
        try:
            self.ros.run(timeout=timeout)
        except Exception:  # roslibpy raises its own timeout error, or a Twisted failure
            self._stop_trying()
            raise WorldError(
                f"rosbridge at {self.url} did not answer within {timeout:g} s"
            ) from None

    @property
    def connected(self) -> bool:
        return bool(self.ros.is_connected) and not self._closed

    def subscribe(self, topic: str, msg_type: str, callback: Callable[[dict], None]) -> None:
        t = self._roslibpy.Topic(self.ros, topic, msg_type, queue_length=1)
        t.subscribe(lambda msg: callback(dict(msg)))
        self._topics.append(t)

    def publisher(self, topic: str, msg_type: str, queue_size: int = 10) -> Publish:
        t = self._roslibpy.Topic(self.ros, topic, msg_type, queue_size=queue_size)
        t.advertise()
        self._topics.append(t)
        bridge = self

        def publish(msg: dict, valid: Callable[[], bool] | None = None) -> None:
            # never queue set-points while the bridge is down: roslibpy would replay them on reconnect
            if not bridge.connected:
                return
            if valid is None:
                t.publish(bridge._roslibpy.Message(msg))
                return
            payload = json.dumps({"op": "publish", "topic": topic, "msg": msg}).encode("utf8")
            bridge._send_if(payload, valid)

        return publish

    def _send_if(self, payload: bytes, valid: Callable[[], bool]) -> None:
        """Write `payload` from the reactor thread if `valid()` still holds there and the socket
        has nothing of ours waiting to go out (a hung bridge: the message would sit behind it)."""
        from twisted.internet import reactor  # noqa: PLC0415 - roslibpy's own transport

        def send() -> None:
            proto = getattr(self.ros.factory, "_proto", None)
            if proto is None or not valid():
                self.dropped += 1
                return
            transport = getattr(proto, "transport", None)
            backlog = len(getattr(transport, "dataBuffer", b"")) + int(
                getattr(transport, "_tempDataLen", 0)
            )
            if backlog:
                self.dropped += 1
                return
            proto.sendMessage(payload, isBinary=False)

        reactor.callFromThread(send)

    def on_status(self, callback: Callable[[dict], None]) -> None:
        def register(proto: Any) -> Any:
            # roslibpy has no handler for "status" (it would log and drop it): ours takes it
            proto._message_handlers["status"] = lambda m: callback(dict(m))
            return proto

        self.ros.factory.on("ready", register)  # every (re)connection
        proto = getattr(self.ros.factory, "_proto", None)
        if proto is not None:
            register(proto)
        self.ros.set_status_level("error", "colearn")  # the v2 protocol's set_level

    def on_close(self, callback: Callable[[], None]) -> None:
        self.ros.on("close", lambda *_: callback())

    def topics(self, timeout: float = 2.0) -> dict[str, str] | None:
        svc = self._roslibpy.Service(self.ros, "/rosapi/topics", "rosapi/Topics")
        try:
            res = svc.call(self._roslibpy.ServiceRequest({}), timeout=timeout)
        except Exception:
            return None
        names, types = list(res.get("topics", [])), list(res.get("types", []))
        return dict(zip(names, types + [""] * (len(names) - len(types))))

    def subscribers(self, topic: str, timeout: float = 2.0) -> list[str] | None:
        svc = self._roslibpy.Service(self.ros, "/rosapi/subscribers", "rosapi/Subscribers")
        try:
            res = svc.call(self._roslibpy.ServiceRequest({"topic": topic}), timeout=timeout)
        except Exception:
            return None
        return [str(n) for n in res.get("subscribers", [])]

    def _stop_trying(self) -> None:
        try:
            self.ros.factory.stopTrying()
        except Exception:
            pass

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for t in self._topics:
            try:
                if t.is_subscribed:
                    t.unsubscribe()
                if t.is_advertised:
                    t.unadvertise()
            except Exception:
                pass
        self._stop_trying()
        # roslibpy only queues writes for its reactor thread (a hold, the unadvertise, the close
        # frame) and returns: a process that ends right after close() ended them unwritten.
        # Wait, bounded, for the close handshake to end the connection: the bridge has then read
        # everything written before the close frame. A hung bridge never answers: give up.
        closed = threading.Event()
        self.ros.on("close", lambda *_: closed.set())
        try:
            if self.ros.is_connected:
                self.ros.close(timeout=CLOSE_WAIT_S)
                closed.wait(CLOSE_WAIT_S)
        except Exception:
            pass
