"""The message transport of the distributed map: a thin layer over Eclipse Zenoh
(PyPI ``eclipse-zenoh``, the ``net`` extra). Nothing else in mavcore imports zenoh.

Endpoints are explicit (``tcp/127.0.0.1:7447``) and multicast scouting is off: a
session reaches exactly the endpoints it is given. Optional user/password
authentication uses Zenoh's ``usrpwd`` transport authentication; ``tls/HOST:PORT``
endpoints encrypt the link (the server's certificate checked against a root CA,
optionally the vehicles' too: mutual TLS).
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from mavcore.errors import DataFormatError

try:  # the optional `net` extra
    import zenoh
    import zenoh.ext as zenoh_ext

    HAVE_ZENOH = True
except ImportError:  # pragma: no cover - reported when a transport is opened
    HAVE_ZENOH = False


class TransportError(RuntimeError):
    """The session could not be opened (bad endpoint, refused authentication, ...)."""


@dataclass
class NetConfig:
    """How a process joins the network. ``mode``: the server is a ``router`` that
    listens; vehicles are ``client`` sessions that connect to it (and reconnect after
    the server restarts). ``lease_ms``: a peer silent this long is dropped (its
    liveliness tokens vanish), so a link that drops is noticed within it."""

    mode: Literal["router", "peer", "client"] = "client"
    listen: list[str] = field(default_factory=list)
    connect: list[str] = field(default_factory=list)
    user: str | None = None
    password: str | None = None
    # The router's accepted users, one "user:password" a line (Zenoh's usrpwd dictionary).
    credentials_file: str | None = None
    # TLS (``tls/...`` endpoints), PEM files: the CA that signed the other end's
    # certificate (a client checks the server's, and its name against the endpoint's
    # host), this end's certificate and key (the server's; a vehicle's with tls_mutual).
    tls_root_ca_certificate: str | None = None
    tls_certificate: str | None = None
    tls_private_key: str | None = None
    tls_mutual: bool = False
    # 800 ms: a silent link (no keep-alive every lease / 4) is noticed within 1 s;
    # measured after a cut: 0.92 s with 800, 1.03-1.64 s with 1000.
    lease_ms: int = 800
    # A client that reaches no server within this (down, or refusing the credentials)
    # fails to open; once open, it reconnects by itself after losing the server.
    connect_timeout_ms: int = 10000
    # How a vehicle sends its keyframes (mavcore.net.messages.KEYFRAME_CODECS): compact
    # (lossy WebP image, depth only where the server reads it) or lossless (PNG image
    # and depth). The server reads both.
    keyframe_codec: str = "compact"

    def __post_init__(self) -> None:
        if self.keyframe_codec not in ("compact", "lossless"):
            raise ValueError(f"keyframe_codec {self.keyframe_codec!r}: choose compact or lossless")

    @classmethod
    def from_mapping(
        cls, data: dict[str, Any], source: Path | None = None, **overrides: Any
    ) -> NetConfig:
        """From the ``net:`` mapping of a configuration file ``source`` (a relative
        ``credentials_file`` is next to it), then ``overrides`` (the command-line options
        that are not None)."""
        where = source if source is not None else Path("<net configuration>")
        if not isinstance(data, dict):
            raise DataFormatError(where, "the net section must be a mapping")
        data = dict(data)
        unknown = sorted(set(data) - set(cls.__dataclass_fields__))
        if unknown:
            raise DataFormatError(where, f"unknown network options: {', '.join(unknown)}")
        for name in _FILE_OPTIONS:  # relative to the configuration file
            value = data.get(name)
            if value and source is not None and not Path(value).is_absolute():
                data[name] = str(source.parent / value)
        data.update({k: v for k, v in overrides.items() if v is not None})
        try:
            return cls(**data)
        except (TypeError, ValueError) as exc:
            raise DataFormatError(where, f"invalid network options: {exc}") from None

    def zenoh_json(self) -> dict[str, Any]:
        conf: dict[str, Any] = {
            "mode": self.mode,
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
            "listen": {"endpoints": list(self.listen)},
            "connect": {"endpoints": list(self.connect)},
            "transport": {"link": {"tx": {"lease": self.lease_ms, "keep_alive": 4}}},
        }
        if self.mode == "client":
            conf["connect"]["timeout_ms"] = self.connect_timeout_ms
            conf["connect"]["exit_on_failure"] = True
        usrpwd: dict[str, Any] = {}
        if self.user is not None:
            usrpwd["user"] = self.user
            usrpwd["password"] = self.password or ""
        if self.credentials_file is not None:
            usrpwd["dictionary_file"] = self.credentials_file
        if usrpwd:
            conf["transport"]["auth"] = {"usrpwd": usrpwd}
        tls = self._tls_json()
        if tls:
            conf["transport"]["link"]["tls"] = tls
        return conf

    def _tls_json(self) -> dict[str, Any]:
        listens = self.mode == "router" or bool(self.listen)
        tls: dict[str, Any] = {}
        if self.tls_root_ca_certificate is not None:
            tls["root_ca_certificate"] = self.tls_root_ca_certificate
        pair = (self.tls_certificate, self.tls_private_key)
        if (pair[0] is None) != (pair[1] is None):
            raise DataFormatError(
                Path("<net configuration>"), "tls_certificate and tls_private_key go together"
            )
        if pair[0] is not None:
            side = "listen" if listens else "connect"
            tls[f"{side}_certificate"], tls[f"{side}_private_key"] = pair
        if self.tls_mutual:
            tls["enable_mtls"] = True
        return tls


_FILE_OPTIONS = (
    "credentials_file",
    "tls_root_ca_certificate",
    "tls_certificate",
    "tls_private_key",
)


class Transport:
    """One Zenoh session: publish/subscribe on keys, queries, liveliness. Callbacks
    run in Zenoh's threads; every entity is undeclared by :meth:`close`."""

    def __init__(self, config: NetConfig):
        if not HAVE_ZENOH:
            raise TransportError(
                "the distributed map needs eclipse-zenoh: pip install 'mavcore[net]'"
            )
        self.config = config
        zconf = zenoh.Config.from_json5(json.dumps(config.zenoh_json()))
        try:
            self._session = zenoh.open(zconf)
        except zenoh.ZError as exc:
            reason = str(exc).split(" at /")[0]  # without the Rust source location
            where = ", ".join(config.connect or config.listen)
            raise TransportError(
                f"cannot open the network session ({where}): {reason} (server down, endpoint "
                "in use, or the credentials refused)"
            ) from None
        self._entities: list[Any] = []
        self._lock = threading.Lock()
        self._closed = False

    def _keep(self, entity: Any) -> Any:
        with self._lock:
            self._entities.append(entity)
        return entity

    def publisher(self, key: str, cache: int = 0, heartbeat_s: float | None = None) -> Publisher:
        """A publisher on ``key``; with ``cache`` > 0, an AdvancedPublisher keeping the
        last ``cache`` samples for late joiners and for recovery of missed samples
        (announced by a heartbeat every ``heartbeat_s``)."""
        pub: Any
        if cache > 0:
            pub = zenoh_ext.declare_advanced_publisher(
                self._session,
                key,
                cache=zenoh_ext.CacheConfig(cache),
                sample_miss_detection=zenoh_ext.MissDetectionConfig(
                    heartbeat=heartbeat_s or 0.5, sporadic_heartbeat=None
                ),
                publisher_detection=True,
                congestion_control=zenoh.CongestionControl.BLOCK,
                reliability=zenoh.Reliability.RELIABLE,
            )
        else:
            pub = self._session.declare_publisher(
                key,
                congestion_control=zenoh.CongestionControl.BLOCK,
                reliability=zenoh.Reliability.RELIABLE,
            )
        return Publisher(self._keep(pub))

    def subscribe(
        self, key: str, callback: Callable[[str, bytes], None], history: bool = False
    ) -> None:
        """Calls ``callback(key, payload)`` for each sample on ``key`` (a key expression).
        ``history``: an AdvancedSubscriber that also gets the cached samples of
        AdvancedPublishers (late join, publishers that appear later) and recovers
        missed ones."""

        def on_sample(sample: Any) -> None:
            callback(str(sample.key_expr), sample.payload.to_bytes())

        sub: Any
        if history:
            sub = zenoh_ext.declare_advanced_subscriber(
                self._session,
                key,
                on_sample,
                history=zenoh_ext.HistoryConfig(detect_late_publishers=True, max_samples=1),
                recovery=zenoh_ext.RecoveryConfig(periodic_queries=None, heartbeat=True),
                subscriber_detection=True,
            )
        else:
            sub = self._session.declare_subscriber(key, on_sample)
        self._keep(sub)

    def queryable(self, key: str, handler: Callable[[str, bytes | None], bytes]) -> None:
        """Answers queries on ``key`` with ``handler(key, query payload or None)``; an
        exception in the handler is sent back as the query's error."""

        def on_query(query: Any) -> None:
            payload = query.payload.to_bytes() if query.payload is not None else None
            try:
                reply = handler(str(query.key_expr), payload)
            except Exception as exc:  # the querier gets the reason
                query.reply_err(f"{type(exc).__name__}: {exc}")
                return
            query.reply(query.key_expr, reply)

        self._keep(self._session.declare_queryable(key, on_query))

    def query(self, key: str, payload: bytes | None = None, timeout_s: float = 5.0) -> bytes:
        """The first reply to a query on ``key``; :class:`TimeoutError` when none
        arrives within ``timeout_s``, :class:`RuntimeError` with the remote reason
        when the queryable failed."""
        replies = self._session.get(key, payload=payload, timeout=timeout_s)
        for reply in replies:
            if reply.ok is not None:
                return bytes(reply.ok.payload.to_bytes())
            err = reply.err
            raise RuntimeError(err.payload.to_string() if err is not None else "query failed")
        raise TimeoutError(f"no reply on {key} within {timeout_s} s")

    def token(self, key: str) -> None:
        """Declares a liveliness token: present while this session lives."""
        self._keep(self._session.liveliness().declare_token(key))

    def watch(self, key: str, callback: Callable[[str, bool], None]) -> None:
        """``callback(key, alive)`` when a liveliness token on ``key`` appears or vanishes
        (tokens present already are reported at once)."""

        def on_sample(sample: Any) -> None:
            callback(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        sub = self._session.liveliness().declare_subscriber(key, on_sample, history=True)
        self._keep(sub)

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            entities, self._entities = self._entities, []
        for e in reversed(entities):
            try:
                e.undeclare()
            except Exception:  # noqa: BLE001 - closing anyway
                pass
        self._session.close()

    def __enter__(self) -> Transport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Publisher:
    def __init__(self, pub: Any):
        self._pub = pub

    def put(self, payload: bytes) -> None:
        self._pub.put(payload)
