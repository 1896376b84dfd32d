# The identifiability monitor's report (ebf_identifier.core.identifiability), published on
# /ebf/identifier/identifiability at identifier.monitor.rate (2 Hz by default) of sample
# time: which varying elements of G and H the data of a sliding window supports.
# Regressor phi = [x; u] (n + m); S = sum phi phi^T over the window (uncentred Gram).

# stamp: the stamp of the last sample in the window (simulation time); frame_id: scenario.
std_msgs/Header header

# Index of the last sample in the window.
uint64 index

# Samples in the window, and the time they span (s).
uint32 window_samples
float64 window

# Regressor names (x1 .. xn, u1 .. um) and their RMS over the window (units of each).
string[] regressors
float64[] regressor_rms

# Smallest eigenvalue of the mean Gram S / N (mixed units squared), and the condition
# number of the uncentred correlation matrix of the excited regressors (inf: singular).
float64 min_eig
float64 cond

# Per row i of G/H (length n): the same over the regressors of the row's varying elements
# (NaN: the row has none).
float64[] row_min_eig
float64[] row_cond

# Per varying element (names such as g21, h13): excitation level (RMS of the part of its
# regressor that the row's other varying regressors do not explain; units of the regressor),
# status, the reason ('' when supported), and whether its adaptation is frozen
# (identifier.monitor.freeze_unexcited).
uint8 SUPPORTED=0
uint8 UNEXCITED=1
uint8 CONFOUNDED=2
string[] elements
float64[] excitation
uint8[] status
string[] reasons
bool[] frozen

# The problems in one line, e.g. "g21 and h21 confounded: x1 and u1 collinear (|corr| 0.9998)".
string verdict
