# A sample the identifier took and did not use, and why. Published on
# /ebf/identifier/rejected (reliable, as the estimates) for each rejected sample of the
# current run, the run whose plant description the identifier follows.
#
# A flow-controlled sender (the plant simulator and the replayer in fast mode) counts it as
# the sample's acknowledgement, as it counts an estimate: a stretch of rejected samples then
# neither fills its window nor ends its run by the acknowledgement timeout. Samples of other
# runs, and bytes that do not decode, are counted in /diagnostics only.

# stamp: when the identifier rejected the sample (its clock). frame_id: the scenario name.
std_msgs/Header header

# The rejected sample's index and run id (PlantSample.index, PlantSample.run_id).
uint64 index
uint64 run_id

# Why: one of ebf_identifier.core.admission.REJECT_REASONS (e.g. "non_finite", "envelope").
string reason

# The rejection in words, naming the sample and the bad value.
string message
