"""The HIL bench: plant FMU, CAN rig, autopilot node, MCAP recording, scenarios and replay."""
