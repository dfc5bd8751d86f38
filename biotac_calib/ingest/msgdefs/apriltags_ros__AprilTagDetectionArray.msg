apriltags_ros/AprilTagDetection[] detections
