"""Topic names of the node graph (one place; nodes, recorder and tests import them)."""

SAMPLE = '/ebf/plant/sample'
DESCRIPTION = '/ebf/plant/description'
STATUS = '/ebf/plant/status'
ESTIMATE = '/ebf/identifier/estimate'
#: the last estimate the plant simulator received, latched, for a restarted identifier
RESUME = '/ebf/identifier/resume'
DIAGNOSTICS = '/diagnostics'
#: the identifiability monitor's reports (lower rate than the estimates)
IDENTIFIABILITY = '/ebf/identifier/identifiability'

#: What the recorder records by default.
RECORDED = (SAMPLE, DESCRIPTION, STATUS, ESTIMATE, DIAGNOSTICS, IDENTIFIABILITY)
