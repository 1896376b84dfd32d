# What the plant simulator is simulating. Published once, latched (transient local,
# depth 1), on /ebf/plant/description.

# stamp: simulation time at which the description was made (0). frame_id: scenario name.
std_msgs/Header header

# Scenario name, e.g. "ebf_sinusoid".
string scenario

# Plant model: "spring" (eq. 36) or "ebf_stol" (appendix A).
string plant

# Number of states n and of inputs m.
uint32 n
uint32 m

# Names and units of the states (length n) and inputs (length m), e.g. "V" / "ft/s".
string[] state_names
string[] state_units
string[] input_names
string[] input_units

# Reference point (absolute values), about which x and u are perturbations.
float64[] x_ref
float64[] u_ref

# Integration and sample step, s: dt_ns / 1e9, kept for readers of bags recorded before dt_ns
# (the step itself is dt_ns, below).
float64 dt

# Length of the control program, s.
float64 duration

# Linearisation at the reference: A = df/dx (n x n) and B = df/du (n x m), row-major.
# Units: (unit of xdot_i) / (unit of x_j) and / (unit of u_k).
float64[] a
float64[] b

# Plant parameters (e.g. "eps1", "eps2" for the spring, the constants of the aircraft).
string[] parameter_names
float64[] parameter_values

# The complete scenario as a ROS 2 parameter file (YAML text), for provenance.
string scenario_yaml

# Last, so that a bag recorded before the field existed keeps its layout up to here.
# This run of the plant: non-zero, drawn anew at every start of the publisher (the plant
# simulator: 64 random bits), and set in every PlantSample of the run (PlantSample.run_id).
# A new run id is a new run for the identifier. 0: unspecified (samples are then not
# checked for their run).
uint64 run_id

# Where each state's and input's time comes from (length n + m, states then inputs), e.g.
# "header.stamp of /joint_states" or "receive time of /cmd" (the topic_adapter); empty for
# the plant simulator, whose samples are stamped with simulation time.
string[] time_sources

# Integration and sample step in integer ns (the step itself: the sample k is stamped
# k * dt_ns). Last, as run_id and time_sources, so that a bag recorded before it keeps its
# layout up to here; 0 in a message from before it (its step is then round(dt * 1e9)).
int64 dt_ns
