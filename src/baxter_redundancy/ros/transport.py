"""How messages reach ROS: over rospy (a ROS 1 node), over roslibpy (a rosbridge websocket), or nowhere.

A transport moves messages as plain data (dicts, the form roslibpy uses; times as
``{"secs", "nsecs"}``) and gives the clock the adapter waits on. Three implementations:

* :class:`RospyTransport`: a rospy node on a ROS 1 master (``ROS_MASTER_URI``); Debian's ROS 1 is
  found by :mod:`baxter_redundancy.ros._debian`.
* :class:`RoslibpyTransport`: a rosbridge websocket (``pip install baxter-redundancy[ros]``), for a
  controller machine without ROS; the robot side runs ``rosbridge_server``.
* :class:`DryRunTransport`: sends nothing; records every message that would be sent, and answers
  with an in-process simulated robot (the ``--dry-run`` of the command line).
"""

from __future__ import annotations

import functools
import os
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any
from urllib.parse import urlparse

from baxter_redundancy.errors import BaxterRedundancyError, InputError
from baxter_redundancy.ros import msgs
from baxter_redundancy.ros._debian import import_ros

Callback = Callable[[dict[str, Any]], None]
Publish = Callable[[dict[str, Any]], None]


class RosConnectionError(BaxterRedundancyError, ConnectionError):
    """No ROS master (or rosbridge) answers at the given address, or a topic stays silent."""


class Transport(ABC):
    """Publish and subscribe by topic name and message type, and wait on a monotonic clock."""

    @abstractmethod
    def advertise(self, topic: str, type_name: str, latch: bool = False) -> Publish:
        """A function that publishes a message (a dict of its fields) on ``topic``."""

    @abstractmethod
    def subscribe(self, topic: str, type_name: str, callback: Callback) -> None:
        """Call ``callback(message as a dict)`` for each message on ``topic`` (from another thread)."""

    def wait_for_subscribers(self, topic: str, timeout: float) -> bool:
        """Wait up to ``timeout`` s until ``topic`` (advertised here) has a subscriber; whether it has."""
        return True

    def clock(self) -> float:
        """Monotonic seconds (the adapter's deadlines and state ages)."""
        return time.monotonic()

    def sleep_until(self, deadline: float) -> None:
        """Return at :meth:`clock` >= ``deadline``."""
        dt = deadline - time.monotonic()
        if dt > 0:
            time.sleep(dt)

    def stamp(self) -> dict[str, int]:
        """The time now as a ROS header stamp (wall clock)."""
        ns = time.time_ns()
        return {"secs": ns // 1_000_000_000, "nsecs": ns % 1_000_000_000}

    def close(self) -> None:  # noqa: B027 (optional)
        """Unregister what this transport advertised and subscribed."""

    def set_param(self, name: str, value: Any) -> None:  # noqa: B027 (optional)
        """Set a parameter on the master's parameter server (where there is one; else nothing)."""

    @property
    def where(self) -> str:
        """Where messages go, for messages to the user."""
        return type(self).__name__


# ---- rospy ---------------------------------------------------------------------------
def master_online(uri: str, timeout: float = 2.0) -> bool:
    """Whether a ROS master answers at ``uri`` within ``timeout`` s (XML-RPC ``getPid``)."""
    import xmlrpc.client

    class _T(xmlrpc.client.Transport):
        def make_connection(self, host: Any) -> Any:
            c = super().make_connection(host)
            c.timeout = timeout
            return c

    try:
        code, _, _ = xmlrpc.client.ServerProxy(uri, transport=_T()).getPid("/baxter_redundancy_probe")
        return bool(code == 1)
    except (TimeoutError, OSError, xmlrpc.client.Error):
        return False


def _check_uri(uri: str) -> str:
    u = urlparse(uri)
    if u.scheme != "http" or not u.hostname or u.port is None:
        raise InputError(
            f"ROS master URI {uri!r} is not of the form http://HOST:PORT (e.g. http://baxter:11311)"
        )
    return uri


_NODE_MASTER: list[str | None] = [None]  # the master of this process's rospy node (one per process)


class RospyTransport(Transport):
    """A rospy node (one per process: a second transport reuses it) on the master at ``master_uri``.

    Args:
        master_uri: ``http://HOST:PORT`` (default: $ROS_MASTER_URI, else ``http://localhost:11311``).
        node_name: the node's name (made unique with a suffix).
        connect_timeout: seconds to wait for the master to answer.

    Raises:
        RosUnavailableError: rospy cannot be imported (names the Debian packages).
        RosConnectionError: no master answers at the URI, or this process's node runs on another master.
        InputError: a malformed URI.
    """

    def __init__(
        self,
        master_uri: str | None = None,
        node_name: str = "baxter_redundancy",
        connect_timeout: float = 10.0,
    ) -> None:
        uri = _check_uri(master_uri or os.environ.get("ROS_MASTER_URI") or "http://localhost:11311")
        self.rospy = import_ros("rospy")
        self.uri = uri
        if not master_online(uri, connect_timeout):
            raise RosConnectionError(
                f"no ROS master answers at {uri} (ROS_MASTER_URI) within {connect_timeout:g} s: start roscore, "
                "or on a Baxter's network set ROS_MASTER_URI=http://<robot>.local:11311 and ROS_IP to this "
                "machine's address"
            )
        if self.rospy.core.is_initialized():
            # the master this process's node registered with at init_node (rosgraph's own answer
            # reads $ROS_MASTER_URI now, which may have changed since: it would hide the mismatch)
            running = _NODE_MASTER[0] or import_ros("rosgraph").get_master_uri()
            if running.rstrip("/") != uri.rstrip("/"):
                raise RosConnectionError(
                    f"this process's ROS node already runs on the master {running}; it cannot join {uri}"
                )
        else:
            os.environ["ROS_MASTER_URI"] = uri  # rospy reads it at init_node
            self.rospy.init_node(node_name, anonymous=True, disable_signals=True)
            _NODE_MASTER[0] = uri
        self._pubs: list[Any] = []
        self._by_topic: dict[str, Any] = {}
        self._subs: list[Any] = []
        self._services: list[Any] = []

    @property
    def where(self) -> str:
        return f"ROS master {self.uri}"

    def advertise(self, topic: str, type_name: str, latch: bool = False) -> Publish:
        cls = msgs.ros_msg(type_name)
        pub = self.rospy.Publisher(topic, cls, queue_size=10, latch=latch, tcp_nodelay=True)
        self._pubs.append(pub)
        self._by_topic[topic] = pub
        build = _builder(cls)

        def publish(fields: dict[str, Any]) -> None:
            pub.publish(build(fields))

        return publish

    def subscribe(self, topic: str, type_name: str, callback: Callback) -> None:
        cls = msgs.ros_msg(type_name)
        self._subs.append(
            self.rospy.Subscriber(topic, cls, lambda m: callback(msgs.to_dict(m)), tcp_nodelay=True)
        )

    def set_param(self, name: str, value: Any) -> None:
        self.rospy.set_param(name, value)

    def serve(self, name: str, srv_type: str, handler: Callable[[dict[str, Any]], dict[str, Any]]) -> None:
        """Answer the service ``name`` (``baxter_core_msgs/<Srv>``): ``handler(request) -> response``,
        both plain data (as :func:`~baxter_redundancy.ros.msgs.to_dict` gives)."""
        mod = msgs.baxter_srv(srv_type.partition("/")[2])
        srv = getattr(mod, srv_type.partition("/")[2])
        build = _builder(srv._response_class)

        def answer(req: Any) -> Any:
            return build(handler(msgs.to_dict(req)))

        self._services.append(self.rospy.Service(name, srv, answer))

    def wait_for_subscribers(self, topic: str, timeout: float) -> bool:
        pub = self._by_topic[topic]
        end = time.monotonic() + timeout
        while pub.get_num_connections() == 0:
            if time.monotonic() > end:
                return False
            time.sleep(0.005)
        return True

    def close(self) -> None:
        for x in self._subs + self._pubs:
            x.unregister()
        for x in self._services:
            x.shutdown("closed")
        self._services.clear()
        self._subs.clear()
        self._pubs.clear()
        self._by_topic.clear()


@functools.cache
def _builder(cls: type) -> Callable[[dict[str, Any]], Any]:
    """``dict -> cls instance``, nested messages and times included (genpy's slots and slot types).

    One builder per class (cached): the nested builders are looked up once, not per message.
    """
    genpy = msgs.genpy_module()
    slots = list(zip(cls.__slots__, cls._slot_types, strict=True))  # type: ignore[attr-defined]

    def build(fields: dict[str, Any]) -> Any:
        kw: dict[str, Any] = {}
        for name, typ in slots:
            if name not in fields:
                continue
            v = fields[name]
            if isinstance(v, list) and typ.endswith("[]") and v and isinstance(v[0], dict):
                item = typ[:-2]
                build_item = _builder(msgs.ros_msg("std_msgs/Header" if item == "Header" else item))
                v = [build_item(x) for x in v]
            elif isinstance(v, dict):
                if typ in ("time", "duration"):
                    v = (genpy.Time if typ == "time" else genpy.Duration)(v["secs"], v["nsecs"])
                else:
                    v = _builder(msgs.ros_msg("std_msgs/Header" if typ == "Header" else typ))(v)
            kw[name] = v
        return cls(**kw)

    return build


# ---- roslibpy (rosbridge) -----------------------------------------------------------------
class RoslibpyTransport(Transport):
    """A rosbridge websocket client (roslibpy), for a controller machine without ROS.

    Args:
        host, port: the rosbridge server (``roslaunch rosbridge_server rosbridge_websocket.launch``
            on the robot's network; port 9090 by default).
        connect_timeout: seconds to wait for the connection.

    Raises:
        RosUnavailableError: roslibpy is not installed (``pip install baxter-redundancy[ros]``).
        RosConnectionError: no rosbridge answers.
    """

    def __init__(self, host: str, port: int = 9090, connect_timeout: float = 5.0) -> None:
        try:
            import roslibpy
        except ImportError:
            from baxter_redundancy.ros._debian import RosUnavailableError

            raise RosUnavailableError(
                "roslibpy is not installed: `pip install baxter-redundancy[ros]` (the rosbridge transport)"
            ) from None
        self._lib = roslibpy
        self.host, self.port = host, port
        self.ros = roslibpy.Ros(host=host, port=port)
        try:
            self.ros.run(timeout=connect_timeout)
        except Exception as exc:
            raise RosConnectionError(
                f"no rosbridge answers at ws://{host}:{port} within {connect_timeout:g} s ({exc})"
            ) from None
        self._topics: list[Any] = []

    @property
    def where(self) -> str:
        return f"rosbridge ws://{self.host}:{self.port}"

    def advertise(self, topic: str, type_name: str, latch: bool = False) -> Publish:
        t = self._lib.Topic(self.ros, topic, type_name, latch=latch, queue_size=10)
        t.advertise()
        self._topics.append(t)
        message = self._lib.Message

        def publish(fields: dict[str, Any]) -> None:
            t.publish(message(fields))

        return publish

    def subscribe(self, topic: str, type_name: str, callback: Callback) -> None:
        t = self._lib.Topic(self.ros, topic, type_name, queue_length=1)
        t.subscribe(lambda m: callback(dict(m)))
        self._topics.append(t)

    def close(self) -> None:
        for t in self._topics:
            try:
                t.unsubscribe() if t.is_subscribed else t.unadvertise()
            except Exception:  # the connection may be gone already
                pass
        self._topics.clear()
        self.ros.close()


# ---- dry run ------------------------------------------------------------------------------
class DryRunTransport(Transport):
    """Sends nothing: every message is recorded, and a :class:`~baxter_redundancy.ros.node.SimNodeCore`
    in this process answers as the robot would, on a virtual clock (no waiting).

    Args:
        core: the simulated robot's node logic (its backend starts where the real run would start).
        on_message: called with ``(topic, type name, fields)`` for each message that would be sent.
    """

    def __init__(
        self, core: Any, on_message: Callable[[str, str, dict[str, Any]], None] | None = None
    ) -> None:
        self.core = core
        self.on_message = on_message
        self.sent: list[tuple[float, str, str, dict[str, Any]]] = []
        self._t = 0.0
        self._subs: dict[str, list[Callback]] = {}

    @property
    def where(self) -> str:
        return "nowhere (dry run)"

    def clock(self) -> float:
        return self._t

    def stamp(self) -> dict[str, int]:
        ns = round(self._t * 1e9)
        return {"secs": ns // 1_000_000_000, "nsecs": ns % 1_000_000_000}

    def advertise(self, topic: str, type_name: str, latch: bool = False) -> Publish:
        def publish(fields: dict[str, Any]) -> None:
            self.sent.append((self._t, topic, type_name, fields))
            if self.on_message is not None:
                self.on_message(topic, type_name, fields)
            self.core.receive(topic, fields, self._t)

        return publish

    def subscribe(self, topic: str, type_name: str, callback: Callback) -> None:
        self._subs.setdefault(topic, []).append(callback)
        self._deliver(self.core.poll(self._t, force=True))

    def _deliver(self, out: list[tuple[str, dict[str, Any]]]) -> None:
        for topic, fields in out:
            for cb in self._subs.get(topic, ()):
                cb(fields)

    def sleep_until(self, deadline: float) -> None:
        """Advance the virtual clock to ``deadline``, letting the simulated robot run and publish."""
        while self._t < deadline:
            t = min(deadline, self.core.next_publish(self._t))
            self._t = t
            self._deliver(self.core.poll(t))
