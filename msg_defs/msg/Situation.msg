# A situation: posture targets before the fault, the wall, the faults and when they happen.
uint32 id
uint64 seed
geometry_msgs/Point right_hand_offset  # m, pre-fault right hand target relative to the start pose
geometry_msgs/Point left_hand_offset   # m, pre-fault left hand target relative to the start pose
Wall wall
Fault[] faults
float64 fault_time                     # s, simulated time at which the faults are applied
