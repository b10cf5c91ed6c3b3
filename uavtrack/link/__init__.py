"""MAVLink plumbing shared by sitl_mock, groundstation and companion: the generated dialect,
UDP endpoints for asyncio, .tlog files, and the ids and mode numbers of the stack."""

import os

# pymavlink reads this when first imported: MAVLink 2 framing everywhere.
os.environ.setdefault("MAVLINK20", "1")
