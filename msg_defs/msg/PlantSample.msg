# One sample of the plant, published once per integration step on /ebf/plant/sample.
#
# States and inputs come twice: as perturbations from the reference point (the x and u of
# the thesis, eq. 25, which is what the identifier uses) and as absolute values. Units are
# those listed in PlantDescription (state_units, input_units); for the EBF/STOL aircraft
# V ft/s, gamma rad, q rad/s, theta rad; u1 dimensionless, delta_e deg, delta_f deg.

# stamp: simulation time of the sample, t = index * dt (t = 0 is the start of the control
# program, so a stamp is a duration, not a wall-clock date). frame_id: scenario name.
std_msgs/Header header

# Sample index k, 0 at the start of the control program.
uint64 index

# State perturbation x - x_ref, length n (units per PlantDescription.state_units).
float64[] x

# Input perturbation u - u_ref, length m (units per PlantDescription.input_units).
float64[] u

# Absolute state, length n.
float64[] x_abs

# Absolute input, length m.
float64[] u_abs
