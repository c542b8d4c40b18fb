"""Interop with real recordings and other tools: ROS 2 bags both ways, Velodyne PCAP in."""
