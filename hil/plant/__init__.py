"""The plant side: the spacecraft FMU, its build, the rig that steps it at the control period, and fault injection."""
