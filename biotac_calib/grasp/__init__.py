"""The two-finger tactile grasp of thesis chapter 4: plant, controller (algorithm 1), the
closed-loop simulation that verifies a calibration, and the offline replay of recorded grasps."""
