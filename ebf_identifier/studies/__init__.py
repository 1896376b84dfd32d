"""Studies built on the offline tools: the thesis's reproduction, the robustness
experiment, the estimator comparison, tuning and sweeps.

Layer 6: imports every layer below; only the command line imports it
(docs/architecture.md).
"""
