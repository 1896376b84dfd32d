# The identifier's estimate after one plant sample, published once per sample on
# /ebf/identifier/estimate. Identifier (eq. 26, 30, 31):
#   ydot = C (y - x) + G x + H u,  Gdot = -Gamma (*) (P e x^T),  Hdot = -Lambda (*) (P e u^T)
# with e = y - x. Everything is in perturbation units (PlantDescription.state_units).

# stamp: the stamp of the sample this estimate answers (simulation time).
# frame_id: scenario name.
std_msgs/Header header

# Index of the sample this estimate answers.
uint64 index

# Number of states n and inputs m.
uint32 n
uint32 m

# Estimated coefficients: G (n x n) and H (n x m), row-major.
float64[] g
float64[] h

# Identifier state y (length n) and identification error e = y - x (length n).
float64[] y
float64[] e

# Linear model (A, B at the reference, same inputs) simulated beside the identifier:
# its state x_linear and its error e_linear = x_linear - x (length n).
float64[] x_linear
float64[] e_linear

# Percent error of eq. 49, 100 e_i / x_i (%); NaN where x_i = 0. Same for the linear model.
float64[] percent_error
float64[] percent_error_linear

# Normalised error, 100 e_i / max(max_{k' <= k} |x_i|, floor_i) (%): the error as a percent
# of the largest excursion of x_i seen so far; defined where x_i crosses zero.
float64[] normalized_error
float64[] normalized_error_linear

# The computable part of the Lyapunov function (eq. 9): e^T P e.
float64 lyapunov

# Gains in force at this sample, after schedules and run-time changes:
# Gamma (n x n) and Lambda (n x m), row-major.
float64[] gamma_gains
float64[] lambda_gains

# Incremented by each accepted run-time gain change (0 = the scenario's gains).
uint32 gains_revision

# Samples the identifier did not process before this one (rejected, lost or missed while
# it was down), counted from the start of the run.
uint64 samples_missed

# Step control of the 'hpcg' integrator (Hamming with step-size control, as IBM SSP's HPCG):
# sub-step halvings (local error above the tolerance) and doublings so far in the run;
# 0 for the fixed-step integrators.
uint64 step_halvings
uint64 step_doublings

# Conditional adaptation (identifier.monitor.freeze_unexcited): 1.0 where the adaptation of
# an element of G (n x n) / H (n x m), row-major, is frozen because the identifiability
# monitor reports it unexcited (/ebf/identifier/identifiability), else 0.0.
float64[] frozen_g
float64[] frozen_h
# The estimator (identifier.method): 'lyapunov' (eq. 26, 30, 31), 'rls', 'kalman' or
# 'gradient' (the discrete alternatives; there y is the one-step prediction).
string method
