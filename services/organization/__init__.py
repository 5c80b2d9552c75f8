"""Organization service: two-layer neural attractor dynamics that sequence the robot's behaviors."""
