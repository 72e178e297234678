# Progress of a running experiment.
string experiment_id
string algorithm
uint64 evaluations
uint64 budget
uint32 tasks
uint32 tasks_solved
float64 tasks_solved_pct            # percent, 0..100
float64 solutions_per_solved_task
float64 evaluations_per_second
uint32 workers                      # workers usable now (matched and not benched), also when idle
