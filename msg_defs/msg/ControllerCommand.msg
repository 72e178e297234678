# Controller node -> simulation node, the answer to one SimStep (lockstep): the command of that control
# period and, in open loop, of the periods after it, computed ahead on the assumption that no hand touches the
# wall for the first time (the simulation node stops applying them at such a touch and sends that step's
# SimStep; the controller then rolls back to it). One round trip thus serves several control periods.
int64 STEP_READY=-1              # step of the answer to EpisodeStart: the controller is ready
uint64 episode
int64 step                       # the SimStep.step this answers: the first control period of this message
uint32 periods                   # consecutive control periods answered (>= 1; 0 in the ready answer)
bool ok                          # false: the QP failed at the last period (the episode ends with controller_failure)
float64[] command                # periods x joints, period after period: servo position targets (rad) or torques
                                 # (N m), description order (the failed period's values are zeros)
float64[] head_height            # m, one per period, in the controller's (undamaged) model (height-gap fall rule)
float64[] base_height
uint32[] relaxed_steps           # one per period: steps of the episode so far solved only after relaxing limits
