std_msgs/Header header
sr_robot_msgs/Biotac[5] tactiles
