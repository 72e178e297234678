"""The ``mtmb`` command line: launcher (``mtmb up``), ``mtmb run`` and the ROS graph tools."""
