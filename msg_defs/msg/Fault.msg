# One joint fault applied at Situation.fault_time.
uint8 PASSIVE=1    # the joint's motor is off: it moves freely (no torque)
uint8 LOCKED=2     # the joint is frozen at its position at the fault time
uint8 AMPUTATED=3  # the limb below this joint is removed

string joint       # joint name in the Talos URDF, e.g. "leg_left_4_joint"
uint8 kind         # PASSIVE, LOCKED or AMPUTATED
