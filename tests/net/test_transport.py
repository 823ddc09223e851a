"""The Zenoh transport on loopback (explicit endpoints, no scouting): publish /
subscribe, queries, liveliness, user/password authentication and TLS."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from mavcore.net.transport import NetConfig, Transport, TransportError


def wait_for(condition: Callable[[], bool], timeout: float = 5.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


def test_publish_query_and_liveliness(endpoint: str) -> None:
    got: list[tuple[str, bytes]] = []
    alive: list[tuple[str, bool]] = []
    with Transport(NetConfig(mode="router", listen=[endpoint])) as server:
        server.subscribe("mavcore/test/**", lambda k, p: got.append((k, p)))
        server.queryable("mavcore/test/echo", lambda k, p: b"echo:" + (p or b""))
        server.watch("mavcore/test/alive/*", lambda k, a: alive.append((k, a)))
        client = Transport(NetConfig(mode="client", connect=[endpoint]))
        try:
            client.token("mavcore/test/alive/v1")
            pub = client.publisher("mavcore/test/data")
            assert client.query("mavcore/test/echo", b"x") == b"echo:x"
            pub.put(b"hello")
            assert wait_for(lambda: got == [("mavcore/test/data", b"hello")])
            assert wait_for(lambda: ("mavcore/test/alive/v1", True) in alive)
        finally:
            client.close()
        assert wait_for(lambda: ("mavcore/test/alive/v1", False) in alive)


def test_queryable_error_reaches_the_querier(endpoint: str) -> None:
    def fail(key: str, payload: bytes | None) -> bytes:
        raise ValueError("no map yet")

    with Transport(NetConfig(mode="router", listen=[endpoint])) as server:
        server.queryable("mavcore/test/q", fail)
        with Transport(NetConfig(mode="client", connect=[endpoint])) as client:
            with pytest.raises(RuntimeError, match="no map yet"):
                client.query("mavcore/test/q")


def test_late_subscriber_gets_the_cached_sample(endpoint: str) -> None:
    with Transport(NetConfig(mode="router", listen=[endpoint])) as server:
        pub = server.publisher("mavcore/test/map", cache=1)
        pub.put(b"v1")
        pub.put(b"v2")
        got: list[bytes] = []
        lock = threading.Lock()

        def on(k: str, p: bytes) -> None:
            with lock:
                got.append(p)

        with Transport(NetConfig(mode="client", connect=[endpoint])) as client:
            client.subscribe("mavcore/test/map", on, history=True)
            assert wait_for(lambda: got == [b"v2"])


def test_wrong_password_is_refused(endpoint: str, tmp_path) -> None:
    creds = tmp_path / "users.txt"
    creds.write_text("uav1:secret\n")
    server_config = NetConfig(mode="router", listen=[endpoint], credentials_file=str(creds))
    good = NetConfig(mode="peer", connect=[endpoint], user="uav1", password="secret")
    bad = NetConfig(mode="peer", connect=[endpoint], user="uav1", password="wrong")
    with Transport(server_config) as server:
        server.queryable("mavcore/test/q", lambda k, p: b"ok")
        with Transport(good) as client:
            assert client.query("mavcore/test/q", timeout_s=5) == b"ok"
        with Transport(bad) as intruder:
            with pytest.raises(TimeoutError):
                intruder.query("mavcore/test/q", timeout_s=1)


def tls_endpoint(endpoint: str) -> str:
    return "tls/localhost:" + endpoint.rsplit(":", 1)[1]


def test_tls_link_checks_the_servers_certificate(endpoint: str, tls_files: Path) -> None:
    d, tls = tls_files, tls_endpoint(endpoint)
    server = NetConfig(
        mode="router",
        listen=[tls],
        tls_certificate=str(d / "server.pem"),
        tls_private_key=str(d / "server.key"),
    )
    with Transport(server) as router:
        router.queryable("mavcore/test/q", lambda k, p: b"ok")
        trusted = NetConfig(connect=[tls], tls_root_ca_certificate=str(d / "ca.pem"))
        with Transport(trusted) as client:
            assert client.query("mavcore/test/q") == b"ok"
        # A server certificate the vehicle's CA did not sign, and a plain TCP client.
        for refused in (
            NetConfig(connect=[tls], tls_root_ca_certificate=str(d / "other.pem")),
            NetConfig(connect=[endpoint]),
        ):
            refused.connect_timeout_ms = 1000
            with pytest.raises(TransportError, match="cannot open the network session"):
                Transport(refused)


def test_mutual_tls_refuses_a_vehicle_without_a_certificate(endpoint: str, tls_files: Path) -> None:
    d, tls = tls_files, tls_endpoint(endpoint)
    ca = str(d / "ca.pem")
    server = NetConfig(
        mode="router",
        listen=[tls],
        tls_root_ca_certificate=ca,
        tls_certificate=str(d / "server.pem"),
        tls_private_key=str(d / "server.key"),
        tls_mutual=True,
    )
    with Transport(server) as router:
        router.queryable("mavcore/test/q", lambda k, p: b"ok")
        vehicle = NetConfig(
            connect=[tls],
            tls_root_ca_certificate=ca,
            tls_certificate=str(d / "uav1.pem"),
            tls_private_key=str(d / "uav1.key"),
            tls_mutual=True,
        )
        with Transport(vehicle) as client:
            assert client.query("mavcore/test/q") == b"ok"
        anonymous = NetConfig(
            connect=[tls], tls_root_ca_certificate=ca, tls_mutual=True, connect_timeout_ms=1000
        )
        with pytest.raises(TransportError):
            Transport(anonymous)


def test_keyframe_codec_is_compact_by_default_and_checked() -> None:
    from mavcore.errors import DataFormatError

    assert NetConfig().keyframe_codec == "compact"
    assert NetConfig.from_mapping({"keyframe_codec": "lossless"}).keyframe_codec == "lossless"
    with pytest.raises(DataFormatError, match="keyframe_codec 'jpeg': choose compact or lossless"):
        NetConfig.from_mapping({}, keyframe_codec="jpeg")
