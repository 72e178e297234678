# The wall the robot may lean on.
float64 distance            # m, from the robot start position to the wall plane
float64 angle               # rad, orientation of the wall about the vertical axis
geometry_msgs/Pose pose     # box centre in the robot start frame (informative)
