"""The configuration file of ``mavcore serve`` and ``mavcore slam --connect``: the
SLAM options (as for ``mavcore slam --config``) plus an optional ``net:`` section
(:class:`mavcore.net.transport.NetConfig`: endpoints, user, password,
credentials_file, lease_ms, tls_root_ca_certificate, tls_certificate,
tls_private_key, tls_mutual, keyframe_codec; file paths relative to the configuration
file)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mavcore.config import _deep_merge, environment_overrides, read_config_mapping
from mavcore.net.transport import NetConfig
from mavcore.slam.config import SlamConfig


def load_configs(path: str | Path | None, **net_overrides: Any) -> tuple[SlamConfig, NetConfig]:
    """(SLAM options, network options) of the file at ``path`` (None: the defaults and
    the environment); ``net_overrides`` are command-line options (None: not given)."""
    data: dict[str, Any] = {}
    source = Path(path) if path is not None else None
    if source is not None:
        data = read_config_mapping(source)
    net = data.pop("net", {}) or {}
    slam = SlamConfig._validate(_deep_merge(environment_overrides(SlamConfig), data), source)
    return slam, NetConfig.from_mapping(net, source, **net_overrides)
