"""The robot model: config, kinematics, statics, URDF generator."""
