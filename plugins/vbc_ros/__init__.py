"""vbc_ros: ROS 2 (and ROS 1) bags as frame sources and as sinks for frames and decoded
events, through ``rosbags`` (``pip install 'vbc[ros]'``). See docs/ros.md."""

#: Modules other plugin packages may import (``tests/core/test_import_rules.py``): the image
#: conversions and the bag reader/writers.
PUBLIC_MODULES: tuple[str, ...] = ("bag", "images")
