"""ROS 2 shells over the core: every module here with a top-level ``main()`` is a node (see cli/nodes.py)."""
