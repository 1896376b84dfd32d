# The life-cycle state of a node of the run, published latched (transient local, depth 1)
# on /ebf/plant/status by the plant simulator, so the other nodes and the orchestrator
# know when the control program has ended or failed.

uint8 STARTING=0
uint8 RUNNING=1
uint8 FINISHED=2
uint8 FAILED=3

# stamp: simulation time of the last sample published. frame_id: scenario name.
std_msgs/Header header

# Fully qualified name of the node this status is about.
string node

# One of the constants above.
uint8 state

# Samples published so far.
uint64 samples

# Samples the program has in all (duration / dt + 1).
uint64 samples_total

# Human-readable detail, e.g. why the run failed.
string message
