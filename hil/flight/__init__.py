"""The flight side: the emulated autopilot node around the firmware model, and the hosts that run it."""
