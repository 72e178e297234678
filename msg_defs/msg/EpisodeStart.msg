# Simulation node -> controller node: an episode begins (the controller restores its fault-time state).
uint64 episode                   # episode id, repeated in every lockstep message of this episode
Situation situation
uint8 hands                      # ContactTargets.HANDS_RIGHT or ContactTargets.HANDS_BOTH
float64[] command                # validated wall coordinates (X, Z) per hand
