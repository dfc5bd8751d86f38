"""One module per container (ROS 1 bag, mcap, sqlite3, the generic rosbags path) behind one dispatch."""
