"""System and component ids, mode numbers and command results the stack uses.

Mode numbers are the real autopilots' (checked against PX4's px4_custom_mode.h and ArduPlane's
mode enum): PX4 custom_mode = main << 16 | sub << 24; ArduPlane custom_mode is the mode number.
"""

from __future__ import annotations

#: The companion computer's component id (MAV_COMP_ID_ONBOARD_COMPUTER).
COMPANION_COMPID = 191
#: The autopilot's component id.
AUTOPILOT_COMPID = 1
#: The ground-station service (a GCS, MAV_COMP_ID_MISSIONPLANNER).
GROUNDSTATION_SYSID = 245
GROUNDSTATION_COMPID = 190
#: The world simulation's sensor feed (the ground stations' sensors, in sitl-mock).
WORLD_SYSID = 250
WORLD_COMPID = 1

PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6
PX4_SUB_AUTO_LOITER = 3
PX4_HOLD = PX4_MAIN_AUTO << 16 | PX4_SUB_AUTO_LOITER << 24  # 50593792
PX4_OFFBOARD = PX4_MAIN_OFFBOARD << 16  # 393216

ARDUPLANE_MANUAL = 0
ARDUPLANE_LOITER = 12
ARDUPLANE_GUIDED = 15

#: (hold-like mode, autonomous mode) custom_mode numbers per autopilot.
MODES = {
    "px4": {"hold": PX4_HOLD, "offboard": PX4_OFFBOARD},
    "ardupilot": {"loiter": ARDUPLANE_LOITER, "guided": ARDUPLANE_GUIDED},
}
AUTONOMOUS_MODE = {"px4": "offboard", "ardupilot": "guided"}
HOLD_MODE = {"px4": "hold", "ardupilot": "loiter"}

MAV_AUTOPILOT = {"px4": 12, "ardupilot": 3}
MAV_TYPE_FIXED_WING = 1
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4
MAV_STATE_CRITICAL = 5

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4

MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_GUIDED_CHANGE_HEADING = 43002
MAV_CMD_CONDITION_YAW = 115
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
MAV_CMD_GET_HOME_POSITION = 410

#: SET_POSITION_TARGET_LOCAL_NED type_mask: velocity + yaw (position, acceleration and yaw
#: rate ignored), as MAVSDK offboard sends it.
TYPE_MASK_VELOCITY_YAW = 2503
TYPE_MASK_IGNORE_VELOCITY = 0b111000
TYPE_MASK_IGNORE_YAW = 1024

#: MAV_CMD_GUIDED_CHANGE_HEADING param3 at or above this (m/s^2, ~10 g) sets no turn limit of
#: its own: what the companion sends for a vehicle whose turn rate is unlimited.
UNLIMITED_LATERAL_ACCEL_MPS2 = 100.0
