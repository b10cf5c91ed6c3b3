"""sitl-mock: the world and the simulated autopilots, behind real MAVLink 2 links.

``CLOCKS`` lives here, not in :mod:`sitl_mock.server`, so that the command line can offer it
without importing the world model.
"""

#: How the mock's world time runs: with the wall clock, as fast as it can, or one step per
#: decision round (lockstep).
CLOCKS = ("realtime", "fast", "lockstep")
