# One sample of the plant, published once per integration step on /ebf/plant/sample.
#
# States and inputs come twice: as perturbations from the reference point (the x and u of
# the thesis, eq. 25, which is what the identifier uses) and as absolute values. Units are
# those listed in PlantDescription (state_units, input_units); for the EBF/STOL aircraft
# V ft/s, gamma rad, q rad/s, theta rad; u1 dimensionless, delta_e deg, delta_f deg.
#
# Bounded: at most MAX_STATES states and MAX_INPUTS inputs, and a frame_id of at most
# SampleHeader.MAX_FRAME_ID bytes, so the type has a maximum serialized size (about 2.4 KB).
# A subscriber can then keep its samples in buffers of that size and refuse a bigger one
# before allocating memory for it (the identifier does: docs/failure.md, "Floods"). The wire
# format (CDR) is that of the unbounded definition this one replaces (float64[], string):
# bags recorded before decode unchanged, and a sample beyond a bound is refused by the
# subscriber, not misread.

# Most states n (x, x_abs) and inputs m (u, u_abs) a sample may have.
uint32 MAX_STATES=64
uint32 MAX_INPUTS=64

# stamp: simulation time of the sample, t = index * dt (t = 0 is the start of the control
# program, so a stamp is a duration, not a wall-clock date). frame_id: scenario name.
SampleHeader header

# Sample index k, 0 at the start of the control program.
uint64 index

# State perturbation x - x_ref, length n (units per PlantDescription.state_units).
float64[<=64] x

# Input perturbation u - u_ref, length m (units per PlantDescription.input_units).
float64[<=64] u

# Absolute state, length n.
float64[<=64] x_abs

# Absolute input, length m.
float64[<=64] u_abs

# Last, so that a bag recorded before the field existed keeps its layout up to here.
# The run this sample belongs to: the run_id of the publisher's PlantDescription. A publisher
# draws a new non-zero run id every time it starts (the plant simulator: 64 random bits),
# publishes it in its latched PlantDescription and sets it in every sample. An identifier
# rejects samples of another run than the current description's ("foreign_run"), and takes
# a description with a new run id as a new run, identified afresh. 0 means "unspecified":
# accepted only while no description with a run id has been received.
uint64 run_id
