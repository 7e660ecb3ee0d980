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


#: asked in the writer's thread just before a message is written: `valid(writable)`. With
#: writable True, False drops the message (a stop came, it is past its time-to-live, or the one
#: it steps on from was dropped) and True means it is written. With writable False the bridge
#: cannot write it now and drops it whatever the answer: the caller records the drop
Valid = Callable[[bool], bool]


class Publish(TypingProtocol):
    def __call__(self, msg: dict, valid: Valid | None = None) -> None: ...


class Bridge(ABC):
    """The few rosbridge operations the world uses; roslibpy in the field, fakes in tests."""

    @property
    @abstractmethod
    def connected(self) -> bool: ...

    @abstractmethod
    def subscribe(self, topic: str, msg_type: str, callback: Callable[[dict], None]) -> None: ...

    @abstractmethod
    def publisher(self, topic: str, msg_type: str, queue_size: int = 10) -> Publish:
        """A function that publishes one message. Its `valid` argument (see `Valid`), when
        given, is asked just before the message is written to the socket, and told whether the
        bridge can write it at all."""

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

        def publish(msg: dict, valid: Valid | None = None) -> None:
            # never queue set-points while the bridge is down: roslibpy would replay them on reconnect
            if not bridge.connected:
                return
            if valid is None:
                t.publish(bridge._roslibpy.Message(msg))
                return
            payload = json.dumps({"op": "publish", "topic": topic, "msg": msg}).encode("utf8")
            bridge._send_if(payload, valid)

        return publish

    def _send_if(self, payload: bytes, valid: Valid) -> None:
        """Write `payload` from the reactor thread if `valid` still holds there and the socket
        has nothing of ours waiting to go out: not behind a hung bridge, and not as the second
        of a burst (a busy reactor runs the set-points queued meanwhile in one turn; written,
        they would reach the driver within a millisecond, several steps at once)."""
        from twisted.internet import reactor  # noqa: PLC0415 - roslibpy's own transport

        def send() -> None:
            proto = getattr(self.ros.factory, "_proto", None)
            transport = getattr(proto, "transport", None)
            # what the kernel has not taken yet, and what this reactor turn already wrote
            backlog = (
                len(getattr(transport, "dataBuffer", b""))
                - int(getattr(transport, "offset", 0))
                + int(getattr(transport, "_tempDataLen", 0))
            )
            writable = proto is not None and backlog <= 0
            # asked even when it cannot be written, so that the streamer hears of the drop: it
            # used to count as written, and the next set-point out stepped on from one the
            # driver never got (two to four steps at once at the driver)
            if not valid(writable) or proto is None or not writable:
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
