<?xml version="1.0"?>
<!-- The uavtrack dialect: common.xml plus the few messages no standard one fits.
     Generated into Python by pymavlink's mavgen (uavtrack/link/dialect.py); never hand-edited. -->
<mavlink>
  <include>common.xml</include>
  <version>3</version>
  <dialect>53</dialect>
  <messages>
    <message id="53100" name="UAVTRACK_OBSERVATION">
      <description>One ground station's noisy observation of one target's state (eq. 3), from the world simulation to the ground-station service. Arena frame: x east, y north.</description>
      <field type="uint64_t" name="time_usec" units="us">World time of the observation.</field>
      <field type="uint8_t" name="station_index">Index of the station in the scenario.</field>
      <field type="uint8_t" name="target_index">Index of the target in the scenario.</field>
      <field type="double" name="x" units="m">Observed position, east.</field>
      <field type="double" name="y" units="m">Observed position, north.</field>
      <field type="double" name="vx" units="m/s">Observed velocity, east.</field>
      <field type="double" name="vy" units="m/s">Observed velocity, north.</field>
    </message>
    <message id="53101" name="UAVTRACK_TRACK">
      <description>A fused target track from the ground-station service. Arena frame: x east, y north.</description>
      <field type="uint64_t" name="time_usec" units="us">World time of the estimate.</field>
      <field type="uint8_t" name="target_index">Index of the target in the scenario.</field>
      <field type="uint8_t" name="target_count">Number of targets the service tracks.</field>
      <field type="double" name="x" units="m">Position, east.</field>
      <field type="double" name="y" units="m">Position, north.</field>
      <field type="double" name="vx" units="m/s">Velocity, east.</field>
      <field type="double" name="vy" units="m/s">Velocity, north.</field>
      <field type="double[10]" name="covariance">Upper triangle of the 4x4 state covariance, row by row.</field>
    </message>
    <message id="53102" name="UAVTRACK_TEAM_MEMBER">
      <description>One UAV of the team as the ground-station service hears its telemetry (the fields of LOCAL_POSITION_NED and ATTITUDE, unchanged).</description>
      <field type="uint64_t" name="time_usec" units="us">World time of the telemetry.</field>
      <field type="uint8_t" name="member_sysid">System id of the UAV.</field>
      <field type="uint8_t" name="member_count">Number of UAVs in this team picture.</field>
      <field type="float" name="north" units="m">LOCAL_POSITION_NED.x</field>
      <field type="float" name="east" units="m">LOCAL_POSITION_NED.y</field>
      <field type="float" name="yaw" units="rad">ATTITUDE.yaw</field>
      <field type="uint8_t" name="status">Bit 0: armed; bit 1: in offboard/guided; bit 2: its companion is heard.</field>
    </message>
    <message id="53103" name="UAVTRACK_WORLD_TICK">
      <description>The world has reached decision step `step`: everything up to this time has been sent before this message. Forwarded by the ground-station service to the companions after the team picture.</description>
      <field type="uint64_t" name="time_usec" units="us">World time of the step.</field>
      <field type="uint32_t" name="step">Decision step index.</field>
      <field type="uint32_t" name="total_steps">Steps in the run; step == total_steps ends it.</field>
      <field type="uint32_t" name="seed">Seed of the world's random draws (policies seed from it too).</field>
    </message>
    <message id="53104" name="UAVTRACK_LOCKSTEP_ACK">
      <description>The sender has done its part of decision step `step` (a companion: sent its setpoint; the ground-station service: sent tracks and the team picture). The world advances in lockstep when every live participant has answered.</description>
      <field type="uint64_t" name="time_usec" units="us">World time of the step.</field>
      <field type="uint32_t" name="step">Decision step index.</field>
    </message>
    <message id="53105" name="UAVTRACK_DECISION">
      <description>A companion's decision at one step, to the ground-station service (for the operator's picture; nothing acts on it): its tracking state, its target, the point it flies at and whether the safety layer changed its action.</description>
      <field type="uint64_t" name="time_usec" units="us">World time of the decision.</field>
      <field type="uint32_t" name="step">Decision step index.</field>
      <field type="uint8_t" name="state">0 passive (no plan), 1 green (senses its target), 2 red (involved, not sensing), 3 yellow (patrolling), 4 search (tracks stale), 5 no-track.</field>
      <field type="uint8_t" name="target_index">Index of its target in the scenario; 255: none.</field>
      <field type="float" name="aim_x" units="m">The point it flies at (the virtual point or relay aim), east; NaN: none.</field>
      <field type="float" name="aim_y" units="m">The point it flies at, north; NaN: none.</field>
      <field type="float" name="heading_change" units="rad">The heading change flown this step, after the safety layer.</field>
      <field type="uint8_t" name="flags">Bit 0: engaged (its companion commands the vehicle); bit 1: the safety layer replaced the policy's action this step.</field>
    </message>
  </messages>
</mavlink>
