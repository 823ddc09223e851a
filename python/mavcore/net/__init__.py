"""Distributed cooperative mapping (thesis Fig 3.1): trackers on the vehicles, the
map server on a ground station, over Eclipse Zenoh (:mod:`mavcore.net.transport`)
with the message format of :mod:`mavcore.net.wire`."""
