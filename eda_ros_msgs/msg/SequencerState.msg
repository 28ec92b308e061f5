# State of the insertion sequencer (Algorithm 1 state machine), published on each transition and periodically.
std_msgs/Header header
# Current and previous state name [-].
string state
string previous_state
# Time spent in the current state [s].
float64 time_in_state
# Insertion depth, positive into the hole [m].
float64 depth
# Contact force magnitude [N].
float64 force
