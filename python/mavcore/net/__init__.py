"""Distributed cooperative mapping (thesis Fig 3.1): trackers on the vehicles
(:mod:`mavcore.net.vehicle`), the map server on a ground station
(:mod:`mavcore.net.server`) and the maps it serves to planners
(:mod:`mavcore.net.planner`: :func:`~mavcore.net.planner.fetch_planner_maps`,
:class:`~mavcore.net.planner.PlannerMapClient`), over Eclipse Zenoh
(:mod:`mavcore.net.transport`) with the message format of :mod:`mavcore.net.wire`."""
