"""What the robot does: the controller base, rolling, the gaits, the transition supervisor."""
