"""The robot in an engine: servos, track drives, the energy meter."""
