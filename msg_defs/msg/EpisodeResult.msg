# The outcome of one episode (one evaluation of a command on a task).
string STATUS_TIMEOUT="timeout"
string STATUS_FALL="fall"
string STATUS_SELF_COLLISION="self_collision"
string STATUS_FORBIDDEN_WALL_CONTACT="forbidden_wall_contact"
string STATUS_CONTROLLER_FAILURE="controller_failure"
string STATUS_INVALID_COMMAND="invalid_command"
string STATUS_WORKER_TIMEOUT="worker_timeout"

uint64 episode                       # id given by RunEpisode
uint32 situation_id
uint8 hands                          # ContactTargets.HANDS_RIGHT or ContactTargets.HANDS_BOTH
float64[] command                    # the evaluated command (see ContactTargets.command)
float64 fitness
string status                        # one of the STATUS_* constants
bool right_reached                   # the right hand touched the wall
geometry_msgs/Point right_contact    # where it first touched, wall coordinates: x = X (along), z = Z (height), y = 0
bool left_reached                    # the left hand touched the wall
geometry_msgs/Point left_contact     # same for the left hand
int32[] cells                        # behavior cells: 2 ints per hand that touched
string[] events                      # human-readable events, in time order
float64 wall_time                    # s, wall-clock duration of the episode
