# State of the optimizer's experiment.
string STATE_IDLE="idle"
string STATE_RUNNING="running"
string STATE_STOPPING="stopping"
string STATE_DONE="done"
string STATE_FAILED="failed"

string state              # one of the STATE_* constants
string message
string results_dir
ExperimentProgress progress
