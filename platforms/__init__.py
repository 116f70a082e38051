"""The hardware side: Stewart hexapod kinematics and envelope, the sustained-force seat."""
