# Controller node -> simulation node, the answer to one SimStep (lockstep).
int64 STEP_READY=-1              # step of the answer to EpisodeStart: the controller is ready
uint64 episode
int64 step                       # the SimStep.step this answers
bool ok                          # false: the QP failed (the episode ends with controller_failure)
float64[] command                # servo position targets (rad) or torques (N m), description order
float64 head_height              # m, in the controller's (undamaged) model, for the height-gap fall rule
float64 base_height
uint32 relaxed_steps               # steps of this episode solved only after relaxing the QP's limits
