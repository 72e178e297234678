# Simulation node -> controller node, once per control period (lockstep): what the controller may know.
uint64 episode
int64 step                       # control periods since the fault
builtin_interfaces/Time stamp    # simulated time
bool touch_right                 # the right gripper touches the wall now
bool touch_left
# The measured state, sent only in closed-loop (torque) actuation; empty otherwise.
float64[] base_qpos              # x y z qw qx qy qz
float64[] base_qvel              # world linear, local angular
float64[] q                      # joint positions, description order (NaN: joint amputated)
float64[] v
