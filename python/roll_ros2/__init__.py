"""ROS 2 bags as roll's logs: reading rosbag2 bags (bag.py), the mapping of their messages to
roll's events that specs write (mapping.py, prolog/ros2_mapping.pl), and the event stream
observing and questions read (reader.py). No ROS 2 install is needed."""
