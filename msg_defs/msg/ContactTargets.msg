# Target contact point(s) on the wall for the hands.
uint8 HANDS_RIGHT=0   # only the right hand reaches for the wall
uint8 HANDS_BOTH=1    # both hands reach for the wall

builtin_interfaces/Time stamp
uint8 hands                # HANDS_RIGHT or HANDS_BOTH
float64[] command          # wall coordinates (X, Z) per hand: 2 values for HANDS_RIGHT, 4 (right, left) for HANDS_BOTH
geometry_msgs/Point right  # the right hand target in the world frame
geometry_msgs/Point left   # the left hand target in the world frame (unused for HANDS_RIGHT)
