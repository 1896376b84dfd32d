"""Reproduce the thesis: run every shipped scenario, judge its reported results, write the doc.

The thesis is "A Scheme for Identification of a Set of Nonlinear Equations"; the results it
reports (sections III.D, IV.B, IV.C) are quoted from its text and the shared reference
``thesis_tables.yaml``. Four parts:

- :mod:`.measures`: the claim measures, pure functions of a run's numbers;
- :mod:`.claims`: the declarative claims table ``config/claims/thesis.yaml`` (per scenario:
  the thesis's words, where it says them, the criterion, the measure and its arguments;
  the extra experiments with no claim; notes and the explained changes of verdict);
- :mod:`.runner`: runs the scenarios with the joint integration (the thesis's set-up, the
  primary column) and with the offline sampled core (the second column), and judges both;
- :mod:`.document`: writes ``docs/reproduction.md`` and copies its figures.

Every verdict is computed: a claim holds or not by its criterion (stated in the document); an
experiment is *reproduced* if all its claims hold, *not reproduced* if none does, *partly*
otherwise; an extra (no thesis claim) has no verdict and is not counted. Nothing here is
tuned to match the thesis.
"""

from ebf_identifier.studies.reproduce.claims import Claim
from ebf_identifier.studies.reproduce.claims import load_claims
from ebf_identifier.studies.reproduce.document import write_doc
from ebf_identifier.studies.reproduce.measures import Outcome
from ebf_identifier.studies.reproduce.measures import Run
from ebf_identifier.studies.reproduce.runner import claims_table
from ebf_identifier.studies.reproduce.runner import judge
from ebf_identifier.studies.reproduce.runner import reproduce
from ebf_identifier.studies.reproduce.runner import run_scenario_offline

__all__ = ['Claim', 'Outcome', 'Run', 'claims_table', 'judge', 'load_claims', 'reproduce',
           'run_scenario_offline', 'write_doc']
